"""The install-time warm-up compiles exactly what the commands then call: after it, simulate and
montecarlo (with and without turbulence, on threads) add no compiled signature to any kernel, so
a fresh process finds every one of them in numba's cache."""

from pathlib import Path

from airdrop.core.integrator import fly, fly_batch
from airdrop.montecarlo.runner import run_montecarlo
from airdrop.simulate import simulate
from airdrop.warmup import warm_up

SMALL = Path(__file__).parent / "data" / "mc_small.yaml"


def test_commands_need_no_signature_beyond_the_warm_up(tmp_path):
    warm_up()
    before = {f: set(f.signatures) for f in (fly, fly_batch)}
    simulate(SMALL, tmp_path / "sim")
    run_montecarlo(SMALL, tmp_path / "mc", n=4, jobs=2, chunk_size=2, quiet=True)
    run_montecarlo(SMALL, tmp_path / "turb", n=2, jobs=1, quiet=True,
                   overrides=["environment.turbulence={sigma_mps: 1.0, length_scale_m: 100}"])
    for f, sigs in before.items():
        assert set(f.signatures) == sigs, f"{f.__name__} compiled a signature the warm-up did not"
