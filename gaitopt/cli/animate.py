"""The walker walking: animate (docs/reference/commands.md)."""

from __future__ import annotations

from gaitopt.cli.common import (
    Failure,
    Interrupted,
    UsageError,
    add_problem,
    add_quiet,
    counted,
    integer,
    load_problem,
    number,
    output_file,
    parse_state,
    progress_bar,
    walk_progress,
)
from gaitopt.periodic.settings import MAX_PERIOD

MAX_ANIMATED_STEPS = 100
"""--steps: the longest walk drawn (every frame is rendered, and a GIF's are held in memory)."""

# As gaitopt.plots.animation has them (a test checks): the parser is built without
# importing matplotlib, so that `gaitopt --help` stays quick.
ANIMATION_SUFFIXES = (".gif", ".mp4")
DEFAULT_STEPS = 4


def register(sub) -> None:
    p = sub.add_parser("animate", help="the walker walking (slope, legs, rolling feet, masses, hip path) "
                       "as a GIF or MP4, from the solved gait or a simulation")
    add_problem(p, saved=True)
    p.add_argument("--out", required=True, metavar="FILE",
                   help=f"the animation to write: {' or '.join(ANIMATION_SUFFIXES)} by suffix (MP4 needs ffmpeg)")
    p.add_argument("--period", type=integer(1, MAX_PERIOD), default=None, metavar="K",
                   help="animate the gait of K steps (default: the gait the walker settles into, as solve finds it)")
    p.add_argument("--steps", type=integer(1, MAX_ANIMATED_STEPS), default=None, metavar="N",
                   help=f"steps drawn, at most {MAX_ANIMATED_STEPS} (default: {DEFAULT_STEPS} rounded up to "
                        f"whole periods of the gait; with --simulate, {DEFAULT_STEPS})")
    p.add_argument("--simulate", action="store_true",
                   help="animate a simulation from the default start (or --state) instead of the solved gait; "
                        "a fall is drawn as it happens")
    p.add_argument("--state", nargs="+", metavar="X",
                   help="with --simulate: the post-impact start, four numbers theta_st theta_sw omega_st "
                        "omega_sw (rad, rad/s), or the same joined by commas")
    p.add_argument("--fps", type=number(1, 60), default=20.0, help="frames per second of walking time, "
                   "1 to 60 (the animation plays in real time; a GIF is written at the nearest rate of 100 / n "
                   "frames a second, at most 50)")
    p.add_argument("--dpi", type=number(20, 300), default=80.0,
                   help="resolution of the frames, 20 to 300 dots per inch (80 makes a GIF of a few hundred kB)")
    add_quiet(p)
    p.set_defaults(run=cmd_animate)


def cmd_animate(args) -> int:
    from gaitopt.base.files import OutputError
    from gaitopt.plots.animation import check_animation_path

    out = output_file(args.out, "--out", ANIMATION_SUFFIXES)
    try:
        check_animation_path(out)
    except OutputError as error:
        raise UsageError(f"--out {error}") from None
    if args.state is not None and not args.simulate:
        raise UsageError("--state is the start of a simulation: give it with --simulate")
    if args.period is not None and args.simulate:
        raise UsageError("--period chooses the solved gait; a simulation (--simulate) walks what it walks: "
                         "give --steps")
    parse_state(args.state)
    if args.problem.endswith(".json"):
        subject, what = _saved(args)
        problem = subject.problem
    else:
        problem = load_problem(args)
        subject = what = None
    state = parse_state(args.state, problem)
    from gaitopt.model.keys import ContactModel

    if problem.model is ContactModel.PIVOTS:
        raise UsageError(f"{problem.name}: animate draws the rolling contact model; this problem sets "
                         "model = \"pivots\" (use --set model=rolling)")
    from gaitopt.plots.animation import (
        animate,
        frame_rate,
        frame_times,
        gait_steps,
        too_large,
    )
    from gaitopt.plots.walker import walk_of

    try:
        if subject is None:
            subject, what = (_simulation(problem, state, args.steps or DEFAULT_STEPS) if args.simulate
                             else _gait(problem, args))
        walk = walk_of(subject, None if args.simulate else gait_steps(subject, args.steps))
    except KeyboardInterrupt:
        raise Interrupted("nothing was written (the animation is written when it is complete)") from None
    refusal = too_large(walk, out, args.fps, args.dpi)
    if refusal:
        raise UsageError(refusal)
    fps = frame_rate(out, args.fps)
    frames = len(frame_times(walk, fps))
    bar = progress_bar(not args.quiet, total=frames, unit="frames", desc=f"writing {out.name}")
    try:
        animate(walk, out, fps=args.fps, dpi=args.dpi,
                progress=None if bar is None else (lambda done, total: bar.update(done - bar.n)))
    except KeyboardInterrupt:
        raise Interrupted(f"nothing was written to {out} (the animation is written when it is complete)") from None
    finally:
        if bar is not None:
            bar.close()
    print(f"{problem.name}: {what}")
    rate = f"{fps:.3g} fps" + (f" (a GIF's frame delays are whole hundredths of a second; {args.fps:g} asked)"
                               if fps != args.fps else "")
    fell = args.simulate and getattr(subject, "fell", False)   # the falling step drawn too, not a step taken
    drawn = f"{counted(len(subject.steps), 'step')} and the fall" if fell else counted(walk.steps, "step")
    print(f"{drawn} drawn, {walk.duration:.2f} s at {rate}: {frames} frames "
          f"written to {out} ({out.stat().st_size / 1e3:.0f} kB)")
    return 0


def _gait(problem, args):
    """The gait solved as `gaitopt solve` solves it, and how it is described."""
    from gaitopt.periodic.orbit import solve
    from gaitopt.periodic.settings import OrbitSettings

    progress, close = walk_progress(not args.quiet)
    try:
        gait = solve(problem, OrbitSettings(period=args.period), progress)
    finally:
        close()
    if not gait.converged:
        raise Failure(f"{problem.name}: no period-{gait.period} gait: {gait.reason} (solver status: {gait.status})")
    from gaitopt.cli.gait import gait_headline, walked_over

    return gait, f"{gait_headline(gait)}{walked_over(gait)}{no_walk_of_the_model(gait)}"     # as solve says it


def no_walk_of_the_model(gait) -> str:
    """'; it is no walk of the model: ...' for a gait whose feet would lift off or slip
    (drawn all the same, as `solve` prints it before it exits 1 saying so)."""
    contact = gait.ground_contact
    if contact is None or contact.walkable:
        return ""
    return "; it is no walk of the model: " + "; ".join(contact.violations())


def _saved(args):
    """The saved gait or powered gait of a .json PROBLEM argument (verified as it loads)."""
    for option, given in (("--set", args.set), ("--simulate", args.simulate), ("--period", args.period)):
        if given:
            raise UsageError(f"{option}: {args.problem} is a saved result, drawn as saved (give a problem to "
                             "solve or simulate)")
    import gaitopt.powered.saved  # noqa: F401  (registers the saved powered gait with load_result)
    from gaitopt.continuation.saved import load_result, saved_words
    from gaitopt.periodic.gait import Gait
    from gaitopt.powered.result import PoweredGait

    saved = load_result(args.problem)
    if isinstance(saved, PoweredGait):
        actuators = ", ".join(a.value for a in saved.actuators) or "no actuators: passive"
        return saved, (f"the saved powered gait ({actuators}): speed "
                       f"{saved.speed:.4g} m/s, step period {saved.step_period:.4g} s, positive work "
                       f"{saved.positive_work_per_step:.4g} J per step")
    if isinstance(saved, Gait):
        from gaitopt.cli.gait import gait_headline

        return saved, f"the saved gait: {gait_headline(saved)}{no_walk_of_the_model(saved)}"
    raise UsageError(f"{args.problem}: {saved_words(saved)}, not a gait (animate draws a saved gait or powered "
                     "gait)")


def _simulation(problem, state, steps: int):
    """The recorded simulation of `steps` steps from `state` (default: the default start)."""
    from gaitopt.hybrid.ground_contact import walk_contact
    from gaitopt.hybrid.simulation import default_start, simulate
    from gaitopt.hybrid.steps import SimulationSettings

    if state is None:
        start = default_start(problem)
        if start.note:
            import sys

            print(f"gaitopt: warning: {start.note}", file=sys.stderr)
        state, where = start.state, "the default start"
    else:
        where = "the given state"
    run = simulate(problem, state, steps, record=True)
    if not run.trajectory.time:   # it ended before its first moment: nothing to draw
        raise Failure(f"nothing to animate: the simulation from {where} ends at once ({run.ending()}; the "
                      "stance leg must rotate forwards, omega_stance > 0)")
    ending = "walked" if not run.outcome.ended_early else run.ending()
    contact = walk_contact(problem, run.steps, SimulationSettings())
    if contact is not None and not contact.walkable:   # drawn all the same, as for a solved gait
        ending += "; it is no walk of the model: " + "; ".join(contact.violations())
    return run, f"a simulation from {where} ({ending})"
