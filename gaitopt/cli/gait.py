"""Commands on one walker: check, describe, keys, simulate, solve
(docs/reference/commands.md)."""

from __future__ import annotations

import math
import sys

import numpy as np

from gaitopt.base.tables import write_csv
from gaitopt.cli.common import (
    Failure,
    Interrupted,
    add_max_steps,
    add_problem,
    counted,
    figure_file,
    ground_contact_line,
    integer,
    load_problem,
    output_file,
    parse_state,
    print_json,
    progress_bar,
    unwalkable,
    walk_progress,
)
from gaitopt.hybrid.ground_contact import falling_lift_off, walk_contact
from gaitopt.hybrid.simulation import default_start, simulate
from gaitopt.hybrid.steps import STATE_CONVENTION, STEP_COLUMNS, SimulationSettings
from gaitopt.model.anthropometry import PROSTHESIS_COM_FRACTION
from gaitopt.model.keys import ContactModel, key_reference
from gaitopt.periodic.attractor import AttractorKind, AttractorSettings
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.orbit import candidate_search_progress, solve
from gaitopt.periodic.settings import MAX_PERIOD, GaitChoice, OrbitSettings, SolveMethod


def register(sub) -> None:
    p = sub.add_parser("check", help="validate a problem file")
    add_problem(p)
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("describe", help="the derived walker and the thesis' ratios mu, beta, nu, gamma")
    add_problem(p)
    p.add_argument("--json", action="store_true", help="print the walker and its ratios as one JSON object")
    p.set_defaults(run=cmd_describe)

    p = sub.add_parser("keys", help="list every problem-file key with unit, default and range")
    p.set_defaults(run=cmd_keys)

    p = sub.add_parser("simulate", help="simulate steps from a post-impact state")
    add_problem(p)
    p.add_argument("--steps", type=integer(1), default=10, help="number of steps (default 10)")
    p.add_argument("--state", nargs="+", metavar="X", help="post-impact state: four numbers theta_st theta_sw "
                   "omega_st omega_sw (rad, rad/s), or the same joined by commas; default: the documented "
                   "default start")
    p.add_argument("--json", action="store_true", help="print the step table as JSON, with the walk's "
                   "ground_contact (its steps' margins, as solve gives a gait's; null for the pivot model, which "
                   "is not judged); the command exits 1 after the table where the stance foot would lift off or "
                   "slip in a finished step, which is no walk of the model; a walk that falls gives "
                   "falling_step_lift_off, where in its last step the foot would leave the ground (null if it "
                   "would not), which does not change the exit status: the walk fell")
    p.add_argument("--csv", metavar="FILE", help="also write the step table to FILE (.csv)")
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("solve", help="the gait the walker walks, solved directly (multiple shooting), "
                       "and the judgement of the walk from the default start")
    add_problem(p)
    p.add_argument("--period", type=integer(1, MAX_PERIOD), default=None,
                   help=f"force the gait of K steps, 1 to {MAX_PERIOD} (default: the gait the walker settles into)")
    p.add_argument("--method", choices=[m.value for m in SolveMethod], default="auto",
                   help="auto: Newton's method, Ipopt if it fails (default)")
    p.add_argument("--gait", choices=[g.value for g in GaitChoice], default="stable",
                   help="which gait of the period when there are several: the one simulation settles to "
                   "(default; where the walk falls, the stable one of least spectral radius that the "
                   "default state's candidate starts lead to), or the longest or shortest step period found")
    add_max_steps(p, "find the gait the walker settles into before calling its walk aperiodic")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object: the saved gait "
                   "(gaitopt.load_result, continue --start read it)")
    p.add_argument("--plot", metavar="FILE", help="write the phase plane and, beside it, the walker at heel "
                   "strike, mid-stance and toe-off (PNG (300 dpi), PDF or SVG by the file's suffix)")
    p.set_defaults(run=cmd_solve)


# ---------------------------------------------------------------------------

def contact_words(problem) -> str:
    """The problem's contact model in words (`model`, with the pivot model's own keys)."""
    if problem.model is ContactModel.PIVOTS:
        return f"the thesis' pivot model ({problem.pivots} pivots, pivot_impact = {problem.pivot_impact.value})"
    return {ContactModel.ROLLING: "exact rolling",
            ContactModel.A4_LIMIT: "the A4 limit of the thesis' pivot model"}[problem.model]


def cmd_check(args) -> int:
    problem = load_problem(args)
    legs = ", ".join(f"{leg.name} ({leg.foot.kind.value} foot)" for leg in problem.legs)
    print(f"{problem.source}: valid. {problem.name}: slope {problem.slope_deg:g} deg, "
          f"hip mass {problem.hip_mass:g} kg, legs {legs}; contact {contact_words(problem)}")
    return 0


def ratio(numerator: float, denominator: float) -> float:
    """numerator / denominator, infinite for a zero denominator (a leg's mass at its foot:
    the simplest walker's length ratio), nan for 0 / 0."""
    if denominator == 0:
        return math.copysign(math.inf, numerator) if numerator else math.nan
    return numerator / denominator


def describe_problem(problem) -> dict:
    """The derived walker, the thesis' ratios, both meanings of total mass and, for a
    [person], every derived number with its unit and source."""
    legs = {leg.name: {"mass": leg.mass, "com_from_ankle": leg.com_from_ankle, "length": leg.length,
                       "inertia": leg.inertia, "foot": leg.foot.as_table()} for leg in problem.legs}
    first, second = problem.legs
    if problem.person is not None:
        walker = problem.person
        ratios = {"mass_ratio": walker.mass_ratio, "length_ratio": walker.length_ratio,
                  "leg_mass_ratio": walker.leg_mass_ratio, "leg_length_ratio": walker.leg_length_ratio}
    else:
        ratios = {"mass_ratio": ratio(problem.hip_mass, first.mass),
                  "length_ratio": ratio(first.length - first.com_from_ankle, first.com_from_ankle),
                  "leg_mass_ratio": ratio(second.mass, first.mass),
                  "leg_length_ratio": ratio(second.length - second.com_from_ankle, first.length - first.com_from_ankle)}
    person_mass = problem.raw["person"]["mass"] if problem.person is not None else None
    # The file's own degrees, not their round trip through radians (3.0000000000000004).
    slope_deg = problem.raw.get("slope_deg", problem.slope_deg)
    return {"problem": problem.name, "source": problem.source, "model": problem.model.value,
            "contact": contact_words(problem), "slope_deg": float(slope_deg),
            "gravity": problem.gravity, "hip_mass": problem.hip_mass,
            "walker_total_mass": problem.total_mass, "person_mass": person_mass,
            "total_mass_meaning": TOTAL_MASS_MEANING, **ratios, "legs": legs,
            "derived_from_person": problem.person is not None, "derived": derived_quantities(problem),
            "warnings": problem.warnings()}


def derived_quantities(problem) -> list[dict]:
    """Each number gaitopt derived rather than read from the file: key, value, unit and source."""
    def row(key, value, unit, source):
        return {"key": key, "value": float(value), "unit": unit, "source": source}

    prefix = "leg" if "leg" in problem.raw else "legs.{}"
    legs = problem.legs[:1] if "leg" in problem.raw else problem.legs
    tables = {leg.name: (problem.raw["leg"] if "leg" in problem.raw else problem.raw["legs"][leg.name]) for leg in legs}
    if problem.person is None:
        return [row(f"{prefix.format(leg.name)}.inertia", leg.inertia, "kg m^2", "mass x radius_of_gyration^2")
                for leg in legs if "radius_of_gyration" in tables[leg.name]]
    walker, person = problem.person, problem.raw["person"]
    rows = [row(d.key, d.value, d.unit, d.source) for d in walker.derived]
    interpolated = bool(person.get("interpolate"))
    how = ("thesis Table 4.1's persons interpolated at person.mass in mu, beta, nu, gamma and the leg length "
           "(thesis Section 5.3)" if interpolated else "lumped from the segments (docs/theory/anthropometry.md)")
    if interpolated:
        rows.append(row("person.leg_length", problem.legs[0].length, "m", how))
    rows.append(row("hip_mass", problem.hip_mass, "kg", f"person.mass less both physiological legs; {how}"))
    segments = walker.segments
    spin = ("parallel-axis theorem over the segments' own inertias and offsets" if segments is not None
            and segments.has_inertia else "0: the thesis' point-mass legs (no radii of gyration)")
    for leg in legs:
        where, table = prefix.format(leg.name), tables[leg.name]
        prosthetic = "prosthesis_mass" in table
        if prosthetic and walker.prosthesis is not None:
            defaults = {"prosthesis_com_height": ("m", f"{PROSTHESIS_COM_FRACTION:g} x person.calf_com_height "
                                                       "(the rule behind thesis Table 4.1)")}
            if segments.has_inertia:
                defaults["prosthesis_radius_of_gyration"] = ("m", "the intact calf and foot's about their common "
                                                             "centre of mass (parallel-axis theorem)")
            values = walker.prosthesis.keys()
            rows += [row(f"{where}.{key}", values[key], unit, source) for key, (unit, source) in defaults.items()
                     if key not in table]
        kind = "the thigh with the prosthetic lower leg" if prosthetic else "thigh, calf and foot"
        for key, unit, what in (("mass", "kg", f"{kind}; {how}"),
                                ("com_from_ankle", "m", f"their common centre of mass; {how}"),
                                ("length", "m", "person.leg_length"),
                                ("inertia", "kg m^2", f"about the leg's centre of mass: {spin}")):
            rows.append(row(f"{where}.{key}", getattr(leg, key), unit, what))
    return rows


TOTAL_MASS_MEANING = ("person_mass is [person] mass: the whole intact person, from which the hip "
                      "(upper-body) mass is person.mass - 2 x the physiological leg; walker_total_mass is what "
                      "the walker carries, hip + both legs, less than the person's when a prosthetic leg is "
                      "lighter than the leg it replaces")


def cmd_describe(args) -> int:
    problem = load_problem(args)
    out = describe_problem(problem)
    if args.json:
        print_json(out)
        return 0
    print(f"{problem.name} ({problem.source})")
    masses = " + ".join(f"{leg.name} leg {leg.mass:.4f}" for leg in problem.legs)
    print(f"  walker total {problem.total_mass:.4f} kg = hip {problem.hip_mass:.4f} + {masses}; "
          f"slope {problem.slope_deg:g} deg; contact {out['contact']}")
    if problem.person is not None and problem.person.prosthetic is not None:
        print(f"  person mass {out['person_mass']:g} kg: the intact person (hip = person.mass - 2 x "
              "physiological leg); the walker carries less when its prosthetic leg is lighter")
    elif problem.person is not None:
        print(f"  person mass {out['person_mass']:g} kg: hip = person.mass - 2 x leg")
    print(f"  mass ratio mu = {out['mass_ratio']:.4f}, length ratio beta = {out['length_ratio']:.4f}, "
          f"leg mass ratio nu = {out['leg_mass_ratio']:.4f}, leg length ratio gamma = "
          f"{out['leg_length_ratio']:.4f} (hip-to-centre-of-mass distances, second leg over first)")
    for leg in problem.legs:
        print(f"  {leg.name}: mass {leg.mass:.4f} kg, centre of mass {leg.com_from_ankle:.6f} m from the "
              f"ankle, length {leg.length:.4f} m, inertia {leg.inertia:.5f} kg m^2 about its centre of mass, "
              f"{leg.foot.kind.value} foot")
    if out["derived"]:
        print("  derived (key = value unit: source):")
    for row in out["derived"]:
        print(f"    {row['key']} = {row['value']:.6g} {row['unit']}: {row['source']}")
    return 0


def cmd_keys(args) -> int:
    for path, key in key_reference():
        default = "required" if key.required else f"default {key.default!r}"
        unit = f" [{key.unit}]" if key.unit else ""
        print(f"{path}{unit}: {key.doc} ({default}; {key.allowed()})")
    return 0


# ---------------------------------------------------------------------------

PIVOTS_NOT_JUDGED = ("ground contact: not judged for the pivot model (its stance foot passes from pivot to pivot "
                     "at discrete transitions; model = \"a4_limit\" or \"rolling\" judges lift-off and slip)")


def cmd_simulate(args) -> int:
    csv_path = output_file(args.csv, "--csv", (".csv",))
    parse_state(args.state)
    problem = load_problem(args)
    state = parse_state(args.state, problem)
    if state is None:   # the default start, saying when no candidate walked (as solve and animate do)
        start = default_start(problem)
        state = start.state
        if start.note:
            print(f"gaitopt: warning: {start.note}", file=sys.stderr)
    steps, outcome, final_state, final_stance, message = [], None, state, None, ""
    bar = progress_bar(not args.json, total=args.steps, unit="steps")
    interrupted = False
    try:
        # In chunks, so that an interrupted run keeps the steps it finished.
        while len(steps) < args.steps:
            run = simulate(problem, final_state, min(64, args.steps - len(steps)), stance=final_stance,
                           settings=SimulationSettings())
            steps += run.steps
            outcome, final_state, final_stance, message = run.outcome, run.final_state, run.final_stance, run.message
            if bar is not None:
                bar.update(len(run.steps))
            if run.outcome.ended_early:
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    rows = [step.as_dict() for step in steps]
    if csv_path and (steps or not interrupted):
        write_csv(csv_path, rows, STEP_COLUMNS)
    if interrupted and outcome is None:
        raise Interrupted("no step was finished; nothing was written")
    # Whether the walk is one of the model: the stance foot held, as solve asks of a gait
    # (and in the step it falls in, where the foot may leave the ground before the fall).
    contact = None if interrupted else walk_contact(problem, steps, SimulationSettings())
    fall = (falling_lift_off(problem, steps[-1].state_after if steps else state, final_stance)
            if not interrupted and outcome.fell else None)
    if args.json:
        print_json({
            "problem": problem.name, "source": problem.source,
            "outcome": "interrupted" if interrupted else outcome.name.lower(),
            "outcome_message": "interrupted" if interrupted else run.ending(),
            "steps_taken": len(steps), "steps": rows,
            "final_state": [float(v) for v in final_state],
            "final_stance_leg": problem.legs[final_stance].name,
            "state_convention": STATE_CONVENTION,
            "ground_contact": contact.to_dict() if contact is not None else None,
            "falling_step_lift_off": {"time": fall[0], "least_normal_reaction": fall[1]} if fall else None,
        })
    else:
        ending = "interrupted" if interrupted else outcome.value + (f" ({message})" if message else "")
        if fall:   # a fall's last moments often pull on the foot; at once, the fall is not the model's
            ending += (f"; in that step the stance foot's normal ground reaction reaches zero {fall[0]:.3g} s in "
                       f"(and {fall[1]:.4g} N): the foot would leave the ground there, which the model does not let it")
        print(f"{problem.name}: {counted(len(steps), 'step')}, {ending}")
        print(f"{'step':>4} {'stance':>13} {'period s':>10} {'angle rad':>10} {'length m':>9} "
              f"{'speed m/s':>9} {'energy J':>11} {'L_h m':>7} {'L_f m':>7}")
        for i, step in enumerate(steps, 1):
            print(f"{i:4d} {step.stance_leg:>13} {step.step_period:10.6f} {step.interleg_angle:10.6f} "
                  f"{step.step_length:9.5f} {step.velocity:9.5f} {step.energy:11.5f} "
                  f"{step.hindfoot_length_used:7.4f} {step.forefoot_length_used:7.4f}")
        if problem.model is ContactModel.PIVOTS and not interrupted:
            print(PIVOTS_NOT_JUDGED)
        lag = 1 if problem.identical_legs else 2   # different legs repeat a stride, not a step
        if len(steps) > lag:
            change = np.max(np.abs(np.array(steps[-1].state_end) - np.array(steps[-1 - lag].state_end)))
            what = "step-to-step" if lag == 1 else "stride-to-stride"
            print(f"{what} change of the heel-strike state: {change:.3e}")
    if interrupted:
        verb = "is" if len(steps) == 1 else "are"
        kept = (f"the {counted(len(steps), 'finished step')} {verb} printed above"
                + (f" and in {csv_path}" if csv_path else ""))
        raise Interrupted(kept)
    if outcome.failed:
        raise Failure(f"{problem.name}: the simulation failed in step {len(steps) + 1}: {outcome.value}"
                      + (f" ({message})" if message else ""))
    if (no_walk := unwalkable(contact, f"{problem.name}: the walk of {counted(len(steps), 'step')} above")) is not None:
        raise no_walk

    return 0


# ---------------------------------------------------------------------------

def _multipliers(gait: Gait) -> str:
    return ", ".join(f"{v.real:.6f}{v.imag:+.6f}i" if v.imag else f"{v.real:.6f}" for v in gait.floquet_multipliers)


def gait_headline(gait: Gait, judged: bool = True) -> str:
    """'period-4 gait, stable (spectral radius 0.64): the walker walks it'."""
    stability = "stable" if gait.stable else "UNSTABLE"
    text = f"period-{gait.period} gait, {stability} (spectral radius {gait.spectral_radius:.6f})"
    if not judged:
        return text
    if gait.walked is True:
        text += ": the walker walks it"
    elif gait.walked is False:
        text += ": the walker does NOT walk it"
    return text


def walked_over(gait: Gait) -> str:
    """' (the 1-step gait it settles into, walked twice over)' for a K-step gait the walker
    walks that is a shorter attractor walked K / d times over; ' (a 1-step gait walked 3 times
    over)' for one that is a shorter gait the walker does not settle into (`least_period`);
    '' otherwise."""
    attractor = gait.attractor
    if gait.walked and attractor is not None and attractor.period and attractor.period < gait.period:
        return f" (the {attractor.period}-step gait it settles into, walked {_times(gait, attractor.period)} over)"
    least = gait.least_period if gait.converged and gait.steps else gait.period
    if least < gait.period:
        return f" (a {least}-step gait walked {_times(gait, least)} over: its steps repeat)"
    return ""


def _times(gait: Gait, shorter: int) -> str:
    times = gait.period // shorter
    return "twice" if times == 2 else f"{times} times"


CONTACT_WORDS = {ContactModel.ROLLING: "", ContactModel.A4_LIMIT: ", A4 limit of the thesis' pivot model",
                 ContactModel.PIVOTS: ", the thesis' pivot model"}
"""What the headline adds for a contact model other than exact rolling."""


def cmd_solve(args) -> int:
    plot = figure_file(args.plot)
    problem = load_problem(args)
    settings = OrbitSettings(period=args.period, method=SolveMethod(args.method), gait=GaitChoice(args.gait),
                             attractor=AttractorSettings(max_steps=args.max_steps))
    progress, close = walk_progress(not args.json)
    try:
        with candidate_search_progress(progress.note if progress else None):
            gait = solve(problem, settings, progress)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written (solve writes its results only when it has them)") from None
    finally:
        close()
    if plot and gait.converged:
        from gaitopt.plots.gaits import phase_plane
        from gaitopt.plots.style import new_figure, save_figure
        from gaitopt.plots.walker import snapshot

        # The walker is drawn on its rolling contact points; a pivot-model gait gets the phase plane alone.
        drawn = problem.model is not ContactModel.PIVOTS
        fig, axes = new_figure(1, 1 + drawn, figsize=(6.4 * (1 + drawn), 4.8), constrained_layout=True,
                               squeeze=False)
        phase_plane(gait, ax=axes[0, 0])
        if drawn:
            snapshot(gait, ax=axes[0, 1])
        save_figure(fig, plot)
    failure = Failure(f"{problem.name}: no period-{gait.period} gait: {gait.reason} (solver status: {gait.status})")
    contact = gait.ground_contact
    no_walk = unwalkable(contact, f"{problem.name}: the period-{gait.period} gait above", gait.status)
    if args.json:   # the saved form, byte for byte what Gait.save writes
        sys.stdout.write(gait.to_json())
        if not gait.converged:
            raise failure
        if no_walk:
            raise no_walk
        return 0
    attractor = gait.attractor
    if not gait.converged:
        raise failure
    if attractor is not None:
        print(f"{problem.name}{CONTACT_WORDS[problem.model]}: {attractor.sentence(None if gait.walked else gait)}.")
    if gait.natural_gait is not None:
        print(f"(also a {gait_headline(gait.natural_gait, judged=False)}: the walk from the default start does "
              "not fall into it)")
    print(f"{gait_headline(gait)}{walked_over(gait)}; solved by {gait.method} in {counted(gait.iterations, 'iteration')}, residual "
          f"{gait.residual:.1e}, verified by simulation to {gait.verification_error:.1e}")
    if (attractor is not None and attractor.kind is AttractorKind.FALLS and not gait.stable
            and problem.model.continuous and args.gait == GaitChoice.STABLE.value):
        # where the walk falls, an unstable answer is given only when no candidate start led to a stable one
        print(f"(none of the default state's candidate starts leads to a stable period-{gait.period} gait)")
    print(f"{'step':>4} {'stance':>13} {'period s':>10} {'angle rad':>10} {'length m':>9} "
          f"{'speed m/s':>9} {'energy J':>11} {'L_h m':>7} {'L_f m':>7} {'arc m':>7}")
    for i, step in enumerate(gait.steps, 1):
        print(f"{i:4d} {step.stance_leg:>13} {step.step_period:10.6f} {step.interleg_angle:10.6f} "
              f"{step.step_length:9.5f} {step.velocity:9.5f} {step.energy:11.5f} "
              f"{step.hindfoot_length_used:7.4f} {step.forefoot_length_used:7.4f} "
              f"{step.rollover_arc_used:7.4f}")
    print(f"Floquet multipliers: {_multipliers(gait)}")
    print(f"cost of transport: {gait.cost_of_transport:.6f} (sin(slope) = {np.sin(problem.slope):.6f})")
    if contact is not None:
        print(ground_contact_line(contact))
    elif problem.model is ContactModel.PIVOTS:   # no stance phases to judge: impulsive pivots
        print(PIVOTS_NOT_JUDGED)
    if problem.model is ContactModel.PIVOTS:   # the norm needs the linearisation of a shooting system
        print("gait sensitivity norm: not computed for the pivot model (its gait is settled by simulation; "
              "model = \"a4_limit\" gives it for the limit)")
    elif not np.isfinite(gait.gait_sensitivity_norm):   # JSON has null for it
        print("gait sensitivity norm: none, the gait is unstable (a one-step slope change is not forgotten)")
    else:
        print(f"gait sensitivity norm: {gait.gait_sensitivity_norm:.6g} (step period in s and step length in m, "
              "per deg of a one-step slope change; Hobbelen and Wisse 2007)")
    print("state0: " + ", ".join(f"{v:.9f}" for v in gait.state0)
          + f"  (post-impact, {problem.legs[gait.stance0].name} stance)")
    if attractor is not None:
        # The reason is about the gait the walk settles onto, which need not be the one above.
        about = "" if gait.walked or attractor.kind is not AttractorKind.PERIODIC else \
            f"the attractor, a {attractor.period}-step gait of spectral radius {attractor.rate:.3g}: "
        detail = f"; {about}{attractor.reason}" if attractor.kind is not AttractorKind.FALLS else ""
        print(f"walk from the default start: {counted(attractor.steps_simulated, 'step')} completed{detail}")
    if plot:
        drawn = "" if problem.model is ContactModel.PIVOTS else " and the walker's snapshot"
        print(f"phase plane{drawn} written to {plot}")
    if no_walk:
        raise no_walk
    return 0
