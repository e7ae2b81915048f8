"""How much the legs' rotational inertia moves the thesis' mid-person results
(results/ch4/inertia.csv; docs/theory/anthropometry.md).

The thesis' walker has point-mass legs.  Real legs have a moment of inertia about
their centre of mass; here the mid person of thesis Table 4.1 (its segment masses
and centre-of-mass heights unchanged) is given Winter's (2009, Table 4.1) radii of
gyration: each segment's radius is Winter's fraction of its length, the lengths
being Winter's Fig 4.1 proportions of the person's leg length (thigh 0.245 / 0.530,
calf 0.246 / 0.530, foot 0.152 / 0.530 of the hip height).  The legs' inertias then
follow by the parallel-axis theorem and the prosthetic lower leg takes the intact
calf and foot's radius of gyration.  Each row is one case: the stride at 2 deg with
the 17 cm forefoot arc of thesis Section 4.4, its stability, asymmetry and the
prosthetic gains that make it symmetric.
"""

from __future__ import annotations

from gaitopt.amputee.asymmetry import SymmetryTarget, asymmetry
from gaitopt.amputee.symmetrize import symmetrize
from gaitopt.model import shipped
from gaitopt.model.problem import Problem, load
from gaitopt.model.segment_tables import WINTER_2009
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings

STRIDE = OrbitSettings(period=2, attractor=None)
FOREFOOT_ARC = 0.17


def winter_radii(problem: Problem) -> dict:
    """person.*_radius_of_gyration of Winter's fractions on the person's leg length."""
    leg_length = problem.raw["person"]["leg_length"]
    hip = WINTER_2009.hip_height
    return {f"person.{segment}_radius_of_gyration": row.radius_of_gyration * row.length / hip * leg_length
            for segment, row in WINTER_2009.rows.items()}


def cases() -> dict[str, Problem]:
    """The thesis' mid person with point-mass legs and with Winter's radii of gyration."""
    base = load(shipped.PROBLEMS / "amputee_mid.toml", {"legs.prosthetic.foot.forefoot_arc": FOREFOOT_ARC})
    return {"point-mass legs (thesis)": base, "legs with Winter's radii of gyration": base.with_values(winter_radii(base))}


def inertia_rows(progress=None) -> list[dict]:
    rows = []
    for case, problem in cases().items():
        stride = solve(problem, STRIDE)
        row = {"case": case, "converged": stride.converged}
        for leg in problem.legs:
            row[f"inertia_{leg.name}"] = leg.inertia
        if stride.converged:
            a = asymmetry(stride)
            row.update(spectral_radius=stride.spectral_radius, stable=stride.stable,
                       interleg_difference=a.interleg_difference, period_difference=a.period_difference)
            for leg in a.legs:
                row[f"step_period_{leg}"] = a.step_period[leg]
                row[f"interleg_angle_{leg}"] = a.interleg_angle[leg]
            walked = solve(problem)
            # the gait the walk settles onto: a stable gait where the walk falls is not walked
            row["walked_period"] = walked.period if walked.converged and walked.walked else None
            for target in SymmetryTarget:
                result = symmetrize(problem, target, ("legs.prosthetic.foot.gain",), start=stride)
                row[f"{target.value}_symmetric_gain"] = (result.parameters["legs.prosthetic.foot.gain"]
                                                         if result.converged else None)
                row[f"{target.value}_symmetric_stable"] = result.gait.stable if result.converged else None
        rows.append(row)
        if progress:
            progress(case)
    return rows
