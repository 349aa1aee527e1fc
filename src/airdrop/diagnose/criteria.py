"""Every threshold, cap and refusal of ``diagnose`` in one table, each with its reason.

The decision procedure (:mod:`airdrop.diagnose.explanations`) reads its numbers from here and
nowhere else; ``diagnosis.json`` carries this table (``criteria``) so a report says by which rule
it decided. A refusal is a code (:data:`REFUSALS`); the report turns codes into text.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Criterion:
    value: float
    reason: str


CRITERIA: dict[str, Criterion] = {
    "minus2_ln_bayes_max": Criterion(
        -10.0, "an effect enters an explanation only with -2 ln B below -10 against the explanation without it: "
               "'very strong' evidence (Kass & Raftery 1995), with the likelihood of its own residuals (effective samples), its "
               "priors and its Occam factor"),
    "minus2_ln_bayes_enter": Criterion(
        -2.0, "a candidate enters the search with 'positive' evidence, -2 ln B below -2 (Kass & Raftery 1995): an "
              "effect that explains most of a misfit but needs a partner to explain the rest (a vertical wind with "
              "an altimeter scale) may join the beam; the final explanation keeps only effects that each hold "
              "with very strong evidence given the others (minus2_ln_bayes_max)"),
    "holdout_z_min": Criterion(
        2.0, "the held-out misfit must fall by at least 2 standard errors of its own block-to-block scatter "
             "(one-sided 2.3 %): the gain is judged against the sampling uncertainty of the held-out error"),
    "train_step_halvings": Criterion(
        3, "the training-blocks refit is one Gauss-Newton step from the fit to all data; a step that raises the "
           "training misfit is halved up to 3 times (1/8 of it) before the fit to all data stands in for it"),
    "bias_prior_sigmas": Criterion(
        10.0, "a sensor offset's search box reaches at least 10 prior sigmas either way (twice the plausibility "
              "limit), whatever the channel's range in the record"),
    "holdout_min_share": Criterion(
        0.1, "the held-out test judges a candidate only where at least 10 % of its change to the residuals falls "
             "on held-out rows; a change that lives in rows no block can split (a one-sample opening at a slow "
             "rate) is judged by the evidence alone, and the report says so (holdout_blind)"),
    "identified_min_information_ratio": Criterion(
        3.0, "every direction of an effect's parameters is pinned by the instrument (Fisher information from "
             "the record's own noise) to at most 1/sqrt(3) of its prior sigma; otherwise its values are the "
             "prior's, not the data's"),
    "plausible_max_prior_sigmas": Criterion(
        4.5, "a value more than 4.5 prior sigmas from the scenario's is not named as a cause (odds below 1e-4 "
             "for a Gaussian prior): it is reported as implausible, with the misfit it absorbs"),
    "consistency_max_z": Criterion(
        3.0, "a sensor fault is a property of the instrument: fitted on the two halves of the record apart, "
             "its values must agree within 3 combined standard errors"),
    "equivalent_max_deviance": Criterion(
        6.0, "explanations whose fits differ by less than 6 in -2 ln L (odds within 20:1 from the data alone) "
             "are equivalent: the data cannot separate them, the priors choose, and both are reported"),
    "at_noise_rms": Criterion(
        1.2, "the residuals are at the noise when every stage and altitude band of every channel has an RMS "
             "within 1.2 noise sigmas (or within the 99.9 % point of pure noise for a short one); then no effect "
             "is searched for"),
    "at_noise_min_points": Criterion(10, "a stage or band with fewer points is not judged on its own"),
    "max_effects": Criterion(3, "at most three effects in one explanation: more is a model to rebuild, not a fix"),
    "swap_alternatives": Criterion(
        3, "after each round every accepted effect is tried out and swapped for each of the 3 most probable "
           "other candidates (stepwise search with swaps)"),
    "beam_width": Criterion(
        2, "the two most probable explanations are carried from round to round (a beam search): an effect "
           "that is implausible alone but plausible beside another one is found on the other line"),
    "final_candidates": Criterion(
        5, "the five most probable explanations fitted anywhere in the search are checked, best first, for the "
           "final choice: the first whose every effect holds given the others (very strong evidence) and that is not "
           "worse on held-out data than the search's own end by 2 standard errors replaces that end"),
    "block_points": Criterion(
        24, "held-out blocks hold at most 24 points: many short blocks, alternating fit / held-out inside every "
            "stage, so every stage, event window and altitude band is in both sets"),
    "block_min_per_stage": Criterion(4, "every stage is cut into at least 4 blocks (two fitted, two held out)"),
    "event_window_s": Criterion(
        3.0, "the first 3 s of a stage (an opening's transient: fill times of 0.1-3 s) alternate fit / held out "
             "row by row, so the transient is in both sets however fast it is sampled"),
    "bound_fraction": Criterion(1e-3, "a value within 0.1 % of its search box's width from an edge is at a limit"),
    "fit_deviance_step": Criterion(
        1.0, "a fit ends at the first step that lowers -2 ln L by less than 1 (the criteria compare -2 ln B "
             "against 10)"),
    "sensor_prior_penalty": Criterion(
        2.0, "a sensor fault starts with prior odds e^-1 against a physical effect (-2 ln odds = 2): instruments "
             "are calibrated, the model's physics is what is in question"),
    "report_min_posterior": Criterion(0.001, "explanations below this posterior probability are not listed"),
}

@dataclass(frozen=True)
class Box:
    lo: float
    hi: float
    relative: bool  # the bounds are factors on the current value
    reason: str


# The search box of every parameter kind a candidate fits. A box is where the fit may look, not what is
# plausible (the priors say that, :mod:`airdrop.diagnose.priors`): wide enough that a fit ending at a
# limit means the effect is not this one.
BOXES: dict[str, Box] = {
    "cd": Box(1 / 3, 3.0, True, "a drag area off by up to a factor 3 either way: far beyond any plausible error"),
    "qbar_slope_per_kpa": Box(-0.9, 5.0, False, "cd (1 + k q / 1 kPa) stays positive up to 1.1 kPa"),
    "reynolds_slope": Box(-0.5, 0.5, False, "cd changes by at most 50 % per e-fold of the Reynolds number"),
    "spline_factor": Box(0.2, 5.0, False, "a free drag function's factor on cd: a factor 5 either way"),
    "k11": Box(0.0, 10.0, False, "measured apparent-mass coefficients of canopies are 0.2-3 (Knacke 1992, ch. 5)"),
    "fill_time_s": Box(0.02, 20.0, False, "from a near-instant pilot chute to a slow reefed main"),
    "gain": Box(0.5, 3.0, False, "opening-force overshoot factors (Knacke's C_k) lie in 1-2"),
    "fill_constant_n": Box(0.5, 40.0, False, "filling distances of 0.5-40 nominal diameters (Knacke 1992, ch. 5)"),
    "peak_factor": Box(1.0, 3.0, False, "an opening overshoot of up to 3 times the steady drag"),
    "riser_stiffness": Box(1 / 30, 30.0, True, "a factor 30 either way of the start: nylon to aramid lines"),
    "riser_damping": Box(0.01, 1.0, False, "lightly damped to critically damped risers"),
    "ejection_speed": Box(0.25, 4.0, True, "a factor 4 either way of the start"),
    "wind_mps": Box(-60.0, 60.0, False, "wind components up to 60 m/s: jet-stream winds"),
    "vertical_mps": Box(-8.0, 8.0, False, "vertical air motion up to 8 m/s: strong convective drafts"),
    "temperature_offset_k": Box(-45.0, 45.0, False, "a day up to 45 K off US76: beyond any recorded mean"),
    "density_scale": Box(0.6, 1.5, False, "a table's density off by -40 % to +50 %"),
    "humidity_scale": Box(0.0, 3.0, False, "a sounding's humidity from dry to three times its value"),
    "relative_humidity_pct": Box(0.0, 100.0, False, "relative humidity over water"),
    "mass_kg": Box(1 / 3, 3.0, True, "a payload mass off by up to a factor 3 either way"),
    "lag_s": Box(0.0, 30.0, False, "a first-order sensor lag of up to 30 s: heavily filtered GPS solutions"),
    "scale": Box(-0.1, 0.1, False, "GPS versus barometric height differ by a few per cent (the day's temperature)"),
    "bias_span": Box(-0.5, 0.5, True, "an offset of up to half the channel's range in the record"),
}


def box(kind: str, current: float = 1.0) -> tuple[float, float]:
    """(low, high) of parameter kind ``kind`` (:data:`BOXES`), around ``current`` where the box is relative."""
    b = BOXES[kind]
    return (current * b.lo, current * b.hi) if b.relative else (b.lo, b.hi)


REFUSALS: dict[str, str] = {
    "not_identified": "not identifiable from these channels",
    "at_bound": "at a search limit",
    "weak_evidence": "evidence too weak",
    "no_gain": "misfit not lowered",
    "holdout": "held-out misfit not lowered by 2 standard errors",
    "implausible": "implausible: more than 4.5 prior sigmas from the scenario's value",
    "inconsistent": "not the same on the two halves of the record",
    "fit_failed": "the fit failed",
}


def value(name: str) -> float:
    """The number of criterion ``name``."""
    return CRITERIA[name].value


def table() -> dict:
    """The criteria as written into diagnosis.json: ``{name: {value, reason}}`` and the search boxes."""
    out = {k: {"value": c.value, "reason": c.reason} for k, c in CRITERIA.items()}
    out["search_boxes"] = {k: {"low": b.lo, "high": b.hi, "relative": b.relative, "reason": b.reason}
                           for k, b in BOXES.items()}
    return out


def refusal_text(code: str, detail: str = "") -> str:
    """The report's text of refusal ``code`` (and its detail: the parameters, the score)."""
    base = REFUSALS.get(code, code)
    return f"{base}: {detail}" if detail else base
