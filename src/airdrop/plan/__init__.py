"""``airdrop plan``: the computed air release point (CARP), the probability of landing in the drop
zone and the release window.

Modules: :mod:`~airdrop.plan.frame` (tangent-plane frame), :mod:`~airdrop.plan.zone` (circle or
GeoJSON polygons, vectorised point-in-polygon), :mod:`~airdrop.plan.cloud` (Monte Carlo landing
clouds with a forecast wind error), :mod:`~airdrop.plan.carp` (release point, probability with its
interval, slip along and across the heading), :mod:`~airdrop.plan.window` (probability map and
window polygons), :mod:`~airdrop.plan.weather` (gridded weather and the iterative route),
:mod:`~airdrop.plan.report` and :mod:`~airdrop.plan.plot` (outputs) and :mod:`~airdrop.plan.job`
(the job function :func:`~airdrop.plan.job.run_plan`).
"""
