"""Amputee studies: symmetrize (the prosthetic foot that makes the stride symmetric)
(docs/reference/commands.md)."""

from __future__ import annotations

import math
import sys

from gaitopt.amputee.asymmetry import Objective, SymmetryTarget
from gaitopt.amputee.design import DEFAULT_BOUNDS
from gaitopt.amputee.symmetrize import (
    BOTH_VARIED,
    SymmetrySettings,
    both_symmetries,
    symmetrize,
)
from gaitopt.cli.common import (
    NUMBER,
    Failure,
    Interrupted,
    UsageError,
    add_max_steps,
    add_problem,
    add_quiet,
    ground_contact_line,
    load_problem,
    number,
    print_json,
    task_progress,
    unwalkable,
)
from gaitopt.periodic.attractor import AttractorSettings


def register(sub) -> None:
    p = sub.add_parser("symmetrize", help="the prosthetic foot that makes an amputee's walk symmetric "
                       "(one Ipopt NLP over the stride gait and the foot)")
    add_problem(p)
    p.add_argument("--target", choices=["interleg", "period", "both"], required=True,
                   help="equal inter-leg angles, equal step periods, or both at once")
    p.add_argument("--vary", default=None, metavar="KEYS",
                   help="comma-separated prosthetic parameters, named as the problem file names them: "
                        "legs.<leg>.foot.<key> (gain, forefoot_arc, hindfoot_arc, vertex_offset, ...) or "
                        "legs.<leg>.prosthesis_mass / prosthesis_com_height / prosthesis_radius_of_gyration "
                        "(default legs.prosthetic.foot.gain; with --target both, the gain and "
                        "legs.prosthetic.foot.forefoot_arc, as gaitopt.both_symmetries)")
    p.add_argument("--objective", choices=[o.value for o in Objective], default="nominal",
                   help="with more parameters than symmetries: closest to the problem's foot "
                        "(nominal), largest stability margin, fastest, or least asymmetry of the "
                        "other kind (default nominal)")
    p.add_argument("--stability-margin", dest="margin", type=number(0, 1, high_open=True), default=None,
                   metavar="M", help="require spectral radius <= 1 - M (0 <= M < 1)")
    p.add_argument("--bounds", action="append", metavar="KEY=LOW:HIGH",
                   help="bounds of a varied parameter in SI units (m, kg), e.g. legs.prosthetic.foot.gain=0.5:4 "
                        "(repeatable; defaults: " + ", ".join(f"{key} {low:g}:{high:g}" for key, (low, high)
                                                             in DEFAULT_BOUNDS.items()) + ")")
    add_max_steps(p, "judge whether the answer's stride is the gait the walker settles into")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    add_quiet(p)
    p.set_defaults(run=cmd_symmetrize)


def parse_bounds(texts) -> dict:
    bounds = {}
    for text in texts or []:
        key, sep, rest = text.partition("=")
        low, sep2, high = rest.partition(":")
        if not (sep and sep2):
            raise UsageError(f"--bounds '{text}': expected KEY=LOW:HIGH")
        if not (NUMBER.fullmatch(low.strip()) and NUMBER.fullmatch(high.strip())):
            raise UsageError(f"--bounds '{text}': expected KEY=LOW:HIGH (SI units), e.g. "
                             "legs.prosthetic.foot.gain=0.5:4")
        if math.isnan(float(low)) or math.isnan(float(high)):
            raise UsageError(f"--bounds '{text}': LOW and HIGH must be numbers (-inf and inf for none)")
        if not float(low) < float(high):
            raise UsageError(f"--bounds '{text}': LOW must be below HIGH")
        if key.strip() in bounds:
            raise UsageError(f"--bounds '{text}': {key.strip()} is bounded twice")
        bounds[key.strip()] = (float(low), float(high))
    return bounds


def cmd_symmetrize(args) -> int:
    problem = load_problem(args)
    if args.vary is None:   # both symmetries are two equations: they need two parameters
        args.vary = ",".join(BOTH_VARIED if args.target == "both" else BOTH_VARIED[:1])
    vary = [v.strip() for v in args.vary.split(",") if v.strip()]
    if not vary:
        raise UsageError("--vary: name at least one prosthetic parameter")
    both = args.target == "both"
    settings = SymmetrySettings(objective=Objective(args.objective), stability_margin=args.margin,
                                attractor=AttractorSettings(max_steps=args.max_steps))
    bounds = parse_bounds(args.bounds)
    progress, close = task_progress(not args.quiet, unit="solves", desc="symmetrize")
    try:
        if both:
            result = both_symmetries(problem, vary, settings, bounds, progress=progress)
        else:
            result = symmetrize(problem, SymmetryTarget(args.target), vary, settings, bounds, progress=progress)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written (symmetrize writes its result only when it has it)") from None
    finally:
        close()
    asked = "both symmetries" if both else f"{args.target} symmetry"
    # The result's reason may itself begin "no gait with ...": say it once.
    reason = result.reason.removeprefix("no gait with ")
    why = f"no gait with {reason}" if reason.startswith(asked) else f"no gait with {asked}: {reason}"
    failure = Failure(f"{problem.name}: {why}")
    contact = result.gait.ground_contact if result.converged and result.gait is not None else None
    no_walk = unwalkable(contact, f"{problem.name}: the symmetric gait found")
    if args.json:
        print_json(result.to_dict())
        if not result.converged:
            raise failure
        if no_walk:
            raise no_walk
        return 0
    report(result, args, problem, vary, both)
    if not result.converged:
        raise failure
    if no_walk:
        raise no_walk
    return 0


def report(result, args, problem, vary, both: bool) -> None:
    """The answer, or the closest gait found, on stdout."""
    stream = sys.stdout
    free = len(vary) > (2 if both else 1)
    objective = args.objective if free else f"{args.objective} (no freedom left to use it)"
    head = "symmetric gait found" if result.converged else "NO symmetric gait; the closest found"
    if result.converged and not result.optimal:
        head += f" (the objective is not certified optimal: {result.status})"
    asked = "both symmetries" if both else f"{args.target} symmetry"
    print(f"{problem.name}: {asked}, objective {objective}: {head}", file=stream)
    print("parameters: " + ", ".join(f"{k} = {v:.6g}" for k, v in result.parameters.items())
          + (f" (at bounds: {', '.join(result.at_bounds)})" if result.at_bounds else ""), file=stream)
    gait, asym = result.gait, result.asymmetry
    if asym is not None:
        legs = asym.legs
        print("inter-leg angle at the strike starting each stance (rad): "
              + ", ".join(f"{leg} {asym.interleg_angle[leg]:.6f}" for leg in legs)
              + f"; difference {asym.interleg_difference:+.3e}", file=stream)
        print("step period (s): " + ", ".join(f"{leg} {asym.step_period[leg]:.6f}" for leg in legs)
              + f"; difference {asym.period_difference:+.3e}", file=stream)
        print("step length (m): " + ", ".join(f"{leg} {asym.step_length[leg]:.6f}" for leg in legs)
              + f"; difference {asym.length_difference:+.3e}", file=stream)
        stability = "stable" if gait.stable else "UNSTABLE"
        multipliers = ", ".join(f"{v.real:.6f}{v.imag:+.6f}i" if v.imag else f"{v.real:.6f}"
                                for v in gait.floquet_multipliers)
        print(f"stride {stability}: spectral radius {gait.spectral_radius:.6f}; multipliers {multipliers}",
              file=stream)
        if gait.ground_contact is not None:
            print(ground_contact_line(gait.ground_contact), file=stream)
        if gait.attractor is not None:
            walked = ("walked: the walker settles into this stride" if gait.walked else
                      f"not known whether walked: {gait.attractor.sentence(gait)}" if gait.walked is None else
                      f"NOT walked: {gait.attractor.sentence(gait)}")
            print(f"{walked} (judged from the default start at these parameters)", file=stream)
