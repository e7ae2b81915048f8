"""The pivot study's REPORT.md (results/pivots): the convergence of the pivot
model to exact rolling summarised from the study's CSV tables, with the text
that explains them (docs/theory/pivots.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gaitopt.base.files import write_text
from gaitopt.base.tables import markdown_table, read_csv
from gaitopt.studies.pivot_study import (
    IMPACTS,
    disk_asymptote,
    envelope,
    envelope_constant,
    fitted_order,
)


def summarise_walker(rows: list[dict]) -> list[dict]:
    """Per case and transition: the envelope order and constant of both errors, e = 3000 values."""
    summary = []
    for case in dict.fromkeys(r["case"] for r in rows):
        for impact in IMPACTS:
            part = [r for r in rows if r["case"] == case and r["pivot_impact"] == impact and r["converged"]]
            if not part:
                continue
            e = np.array([r["pivots"] for r in part], dtype=float)
            item = {"case": case, "pivot_impact": impact, "values": len(part),
                    "rolling_step_period_s": part[0]["rolling_step_period_s"],
                    "rolling_interleg_angle_rad": part[0]["rolling_interleg_angle_rad"],
                    "largest_scatter": max(max(r["period_scatter_s"], r["angle_scatter_rad"]) for r in part)}
            for key, name in (("period_error_s", "period"), ("angle_error_rad", "angle")):
                err = np.array([r[key] for r in part])
                idx = envelope(e, err)
                item[f"{name}_envelope_order"] = fitted_order(e[idx], err[idx])
                item[f"{name}_envelope_constant"] = envelope_constant(e, err)
                item[f"{name}_error_at_largest_e"] = float(err[-1])
                # convergence to its own limit: differences from the largest e
                own = np.abs(err[:-1] - err[-1])
                item[f"{name}_self_order"] = fitted_order(e[:-1][own > 0], own[own > 0]) if np.any(own > 0) else math.nan
            if isinstance(part[0].get("limit_period_error_s"), float):
                for key, name in (("limit_period_error_s", "limit_period"), ("limit_angle_error_rad", "limit_angle")):
                    err = np.array([r[key] for r in part])
                    idx = envelope(e, err)
                    item[f"{name}_envelope_order"] = fitted_order(e[idx], err[idx])
                    item[f"{name}_envelope_constant"] = envelope_constant(e, err)
                item["limit_step_period_s"] = part[0]["limit_step_period_s"]
                item["limit_interleg_angle_rad"] = part[0]["limit_interleg_angle_rad"]
            item["largest_e"] = int(e[-1])
            item["step_period_at_largest_e"] = part[-1]["step_period_s"]
            item["interleg_angle_at_largest_e"] = part[-1]["interleg_angle_rad"]
            summary.append(item)
    return summary


def write_report(out: Path) -> Path:
    """results/pivots/REPORT.md from the study's CSV files."""
    disk = read_csv(out / "disk.csv")
    walker = read_csv(out / "walker.csv")
    cost = read_csv(out / "cost.csv")
    counts = np.array([r["pivots"] for r in disk], dtype=float)
    errors = np.array([r["error_m"] for r in disk])
    idx = envelope(counts, errors)
    large = counts >= 640
    disk_orders = {
        "all": fitted_order(counts, errors),
        "envelope": fitted_order(counts[idx], errors[idx]),
        "large": fitted_order(counts[large], errors[large]),
    }
    sign_change = next((int(counts[i]) for i in range(1, len(errors)) if errors[i] * errors[i - 1] < 0), None)

    b = disk_asymptote(disk)
    summary = summarise_walker(walker)
    text = _REPORT.format(
        disk_table=markdown_table(disk, ["pivots", "distance_m", "error_m", "error_over_dissipation_estimate",
                                 "seconds"]),
        exact=disk[0]["exact_m"], sign_change=sign_change, asymptote=b,
        order_all=disk_orders["all"], order_envelope=disk_orders["envelope"], order_large=disk_orders["large"],
        order_last=fitted_order(counts[-2:], errors[-2:]),
        summary_table=markdown_table([x for x in summary if x["pivot_impact"] == "rigid"],
                             ["case", "pivot_impact", "rolling_step_period_s",
                                       "step_period_at_largest_e", "period_envelope_order",
                                       "period_envelope_constant", "angle_envelope_order",
                                       "angle_envelope_constant", "largest_scatter"]),
        leg_mass_table=markdown_table(read_csv(out / "a4_leg_mass.csv"),
                              ["leg_to_hip_mass", "rolling_step_period_s", "a4_limit_step_period_s",
                               "relative_difference"]),
        walker_table=markdown_table([r for r in walker if r["pivots"] in (10, 40, 160, 640, 2560, 5000)],
                            ["case", "pivot_impact", "pivots", "step_period_s", "period_error_s",
                             "interleg_angle_rad", "angle_error_rad", "solve_seconds"]),
        cost_targets=markdown_table([r for r in cost if r["quantity"].startswith("relative")],
                            ["quantity", "pivots_for_step_period", "pivots_for_interleg_angle"]),
        cost_3000=markdown_table([r for r in cost if r["quantity"].startswith("e = 3000")],
                         ["quantity", "step_period_error_s", "predicted_period_error_bound_s",
                          "interleg_angle_error_rad", "predicted_angle_error_bound_rad",
                          "settle_by_simulation_s", "settle_steps", "rolling_direct_solve_s", "ratio",
                          "pivot_step_s", "rolling_step_s"]),
        **_a4_numbers(summary),
    )
    path = out / "REPORT.md"
    write_text(path, text)
    return path


def _a4_numbers(summary: list[dict]) -> dict:
    def find(case_start, impact):
        return next(s for s in summary if s["case"].startswith(case_start) and s["pivot_impact"] == impact)

    rigid, thesis = find("rollover", "rigid"), find("rollover", "thesis")
    return {"a4_period": thesis["step_period_at_largest_e"], "a4_angle": thesis["interleg_angle_at_largest_e"],
            "a4_limit_period": thesis["limit_step_period_s"], "a4_limit_angle": thesis["limit_interleg_angle_rad"],
            "a4_rel": thesis["limit_step_period_s"] / thesis["rolling_step_period_s"] - 1,
            "a4_order": thesis["limit_period_envelope_order"],
            "a4_angle_order": thesis["limit_angle_envelope_order"],
            "rolling_period": rigid["rolling_step_period_s"],
            "rolling_angle": rigid["rolling_interleg_angle_rad"], "largest_e": thesis["largest_e"],
            "a4_table": markdown_table([x for x in summary if x["pivot_impact"] == "thesis"],
                               ["case", "rolling_step_period_s", "limit_step_period_s",
                                "step_period_at_largest_e", "limit_period_envelope_order",
                                "limit_period_envelope_constant", "rolling_interleg_angle_rad",
                                "limit_interleg_angle_rad", "limit_angle_envelope_order"])}


_REPORT = """# The discrete pivot-point model against exact rolling

Generated by `make pivots` (`gaitopt pivot-study all --out results/pivots`) from
`disk.csv`, `walker.csv` and `cost.csv` in this folder; figures `disk.png`,
`walker.png`, `cost.png`. Code: `gaitopt/pivots.py` (the model),
`gaitopt/pivot_study.py` (the studies).

## How the pivots are placed

*The thesis* (Sections 3.2.2 and 3.3.1) generates its pivots while it time-steps:
at each time step it checks whether the shape has dipped below the slope (eq
3.9) and takes the second intersection of the slope line through the current
pivot with the shape as the next pivot (eq 3.10); "the value of the time-step t*
between each pivot point is assumed to be sufficiently small" (Section
4.2.1.2). Its pivots are therefore points of the smooth shape whose spacing is
the arc rolled in one time step, and its model depends on the time grid.

*gaitopt* puts e pivots on each roll-over shape in advance, equally spaced in arc
length from the heel S1 to the toe S4 (both included): at a steady rolling speed
the thesis' spacing is the same. The first pivot after heel strike is the smooth
shape's contact point at that moment (eq 3.7), or S1 when that point would lie
behind the heel (eq 3.8); the next pivot is the first fixed one ahead of it. A
pivot b touches the slope when the chord from the current pivot a is parallel to
it, at the leg angle atan2(b_y - a_y, b_x - a_x), an event located exactly.
With fixed pivots the pivot model is an autonomous hybrid system: its gaits are
exact periodic orbits, found by Newton's method on the simulated return map
(`gaitopt solve` accepts the model), and its settled walk has **no step-to-step
scatter** beyond the integration accuracy: over 10 steps after the solved gait
the step period and inter-leg angle repeat to within 3e-11 (column
`largest_scatter` below). The oscillations the thesis shows in Fig 3.6 come from
its time-stepped pivot generation, not from the discretisation of the shape.

## Pivot transitions, and the thesis' printed equations

Between pivots the walker is gaitopt's model with the contact point held fixed
(the double pendulum about the pivot; equivalent to the virtual legs of eq
3.11-3.17). At a new pivot b the configuration is unchanged and:

* `pivot_impact = "rigid"`: the rigid-body impulse balance, M_b dq+ =
  sum_i m_i J_i,b^T v_i- (conserves the angular momentum of the whole walker
  about b and of the swing leg about the hip; a test checks both);
* `pivot_impact = "thesis"`: assumption A4, dtheta_sw+ = dtheta_sw-, and the
  whole walker's angular momentum about b conserved, solved for dtheta_st+.

Checked against the printed equations:

* **eq 3.19-3.21** (A4): correct. Written out in a test (`tests/hybrid/test_pivots.py`)
  they give our `thesis` transition to rounding: H12 = 0 holds because, with the
  swing rate kept, the swing leg's own rotation term m c^2 - m c l cos(...) is the
  same before and after the transition and cancels.
* **eq 3.12-3.15**: the angles use atan with a case split on the sign of x_p,
  singular when a pivot is under the ankle (x_p = 0, which Fig 3.4 shows can
  happen); eq 3.14 uses (x_c, y_c) where (x_p, y_p) is meant. An atan2 of the
  pivot-to-hip vector is what is meant.
* **eq 4.17**: its first line (H11 in m_u, l_ur, a_ur, theta_mur) is a garbled
  duplicate of the second, which is eq 3.20 with the leg masses m_s, m_ns
  separated and is correct; **eq 4.19** H22 = H_d is correct in eq 4.16's
  normalisation (it keeps the swing rate).
* **eq 4.2-4.4** (the single-support matrices of unequal legs): the squares on
  a_vs and l_vs are missing from M11, C21 should carry dtheta_vs as eq 3.33 does,
  and the swing term of K uses m instead of m_ns; **eq 3.26-3.30** and
  **4.10-4.13** (heel strike) are garbled (a stray "cos m", repeated lines). gaitopt
  derives all of these instead (`gaitopt/walker.py`).

## 1. Rolling disk (Section 3.3.5.1, Fig 3.5)

A point mass at the centre of a disk of radius 10 m (leg masses 1e-12 of it)
starts at rest on its first pivot and rolls down 4 deg for 4 s; the NP pivots
are spread over 6 m of arc. Analytic distance: g sin(phi) t^2 / 2 = {exact:.6f} m.

{disk_table}

The pivot disk is ahead of the analytic disk for few pivots and behind it for
many; the error changes sign just below NP = {sign_change}. Two effects compete. Each
pivot impact keeps cos(da) of the hub's speed (da = spacing / R), so over a
distance S the disk loses speed at a rate that makes it fall short, at fixed
time, by S^2 spacing / (6 R^2) = {asymptote:.4f} m / (NP - 1) (derivation: with
K = v^2 / 2 and one impact per spacing, dK/ds = g sin(phi) - K da^2 / spacing = g sin(phi) - K spacing / R^2,
so K = g sin(phi) (s - spacing s^2 / (2 R^2)) to first order, and the time to
cover S grows by the factor 1 + spacing S / (12 R^2)): first order and
negative. The polygon's geometry (the hub rising over each pivot, and starting at
the top of the first one) adds a positive error that decays faster: the column
`error_over_dissipation_estimate` rises towards 1 as NP grows (its shortfall
falls by about sqrt(2) per doubling, i.e. the correction is O(NP^(-3/2))).
Fitted orders of |error|: {order_all:.2f} over all NP (dominated by the positive,
faster-decaying part), {order_envelope:.2f} for the upper envelope, {order_large:.2f}
for NP >= 640 (the turn-over), {order_last:.2f} between the two largest NP: the
asymptotic order is 1, approached from below.

## 2. The walker (Section 3.3.5.2, Fig 3.6)

Mass ratio 2, length ratio 1, 2 deg; the thesis' roll-over shape (hindfoot and
forefoot 16 cm, gains 0.8, no midfoot), an arc foot (R = 0.4 m, 15 cm each
way), and, in the spirit of Fig 4.4, two different legs on the roll-over feet
(one leg 25 % lighter with its centre of mass 10 cm higher; period-2 gaits;
the tables show the first step, `walker.csv` both). For every e the pivot model's gait is solved, then walked for 10 steps to
measure the scatter. Errors are against the exact rolling model's gait, solved
directly. Envelope orders are least-squares fits to the upper envelope of
|error|; the constant C is the smallest with |error| <= C / e at every e.

{summary_table}

Selected rows (all in `walker.csv`):

{walker_table}

**The rigid-body transition converges to exact rolling at first order**, with
envelope orders close to 1 for both feet and both quantities; it is smooth here
because in these gaits the heel strikes while the contact is beyond the heel
(eq 3.8: the first pivot is S1), so no pivot moves relative to the heel-strike
contact as e changes.

**The thesis' transition (A4) does not converge to exact rolling.** For the
thesis' walker its step period tends to {a4_limit_period:.6f} s against
{rolling_period:.6f} s for exact rolling ({a4_rel:+.2%}), and its inter-leg angle to
{a4_limit_angle:.6f} rad against {rolling_angle:.6f} rad. This is a modelling
difference, not a discretisation error. At every pivot the contact impulse also
acts on the swing leg through the hip and changes its angular velocity by an
amount of first order in the angle between successive chords; over the
thousands of pivots of a step these changes add up to a finite part of the
swing leg's motion, in the limit exactly its response to the hip acceleration
that the moving contact causes. The rigid-body transition keeps it and tends
to rolling; A4 discards it. Its limit is a different continuous model, derived
in `walker.a4_limit_dynamics` (model = "a4_limit"): between pivots the walker follows the dynamics
f_piv about a fixed pivot at the current contact, and A4's transitions add
(f_roll - f_piv) to the stance acceleration only, rescaled so that the angular
momentum about the contact is restored with the swing rate kept:

    theta_st'' = f_roll,st + (b / a) (f_roll,sw - f_piv,sw),   theta_sw'' = f_piv,sw,

with L_C = a dtheta_st + b dtheta_sw. The A4 pivot model converges to that
model's gait at first order (envelope orders against the limit below; the
limit's gait is solved by shooting and checked by one period of scipy's DOP853,
which returns to it to 1e-9, independently of the pivot code):

{a4_table}

The difference is in the swing leg's *motion*, not in its inertia. Making the
legs lighter removes the swing leg's back-reaction on the stance leg (b / a -> 0
in the stance equation), but not the change in how the swing leg itself swings:
a massless swing leg is still a pendulum driven by the hip's acceleration, and
A4 withholds the part of that acceleration which the rolling contact causes. The
heel strike then comes at another moment. The thesis' feet and slope with legs
of the given fraction of the hip mass (`a4_leg_mass.csv`):

{leg_mass_table}

The A4 limit stays about 2.6 % off exact rolling however light the legs are. It
coincides with exact rolling only where the contact does not move (point feet:
f_roll = f_piv), or where no swing leg matters (the rolling disk). So the
READING-GUIDE's remark that both transitions "tend to the same limit as the
number of pivots grows" does not hold for rolling feet: the thesis' e = 3000
results are A4-limit results, about {a4_rel:+.1%} off exact rolling in step
period for its walker.

## 3. Cost: how large must e be, and what does e = 3000 buy

From the rigid transition's envelope constants (thesis walker), the e needed for
a relative accuracy of the step period and the inter-leg angle:

{cost_targets}

The thesis' e = 3000 (rigid transition) against the exact rolling model; the
pivot model's gait is reached by simulating from the default start until the
step-to-step change is below 1e-9, the rolling model's by its direct solve:

{cost_3000}
"""
