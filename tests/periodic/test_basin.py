"""Basins of attraction (gaitopt.periodic.basins): the batched simulation against the event-resolved
one, the classification, Dask chunks, the command."""

import json

import numpy as np
import pytest

from gaitopt import cli
from gaitopt.hybrid.batch_walk import BasinOutcome, simulate_batch
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import load, loads
from gaitopt.periodic.basins import BasinSettings, basin, gait_points
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings


@pytest.mark.parametrize("name", ["goswami", "rollover_gain08"])
def test_batched_steps_agree_with_the_event_resolved_simulation(name):
    """Six perturbed starts, three steps each: the batched RK4 (5 ms, events by secant)
    ends within 1e-7 of CVODES at 1e-12 with Newton-located events (RK4's global error
    at this step is about 1e-9 per step; the bound leaves a factor 30)."""
    problem = load(f"problems/{name}.toml")
    gait = solve(problem)
    rng = np.random.default_rng(0)
    states = gait.state0 + rng.normal(0, [0.01, 0.0, 0.05, 0.0], (6, 4))
    outcome, _, steps, last = simulate_batch(problem, states, gait.stance0, [], BasinSettings(steps=3, tol=1e-14))
    for state, o, n, end in zip(states, outcome, steps, last):
        run = simulate(problem, state, 3, stance=gait.stance0)
        assert n == len(run.steps)
        if n == 3:
            assert o in (BasinOutcome.OTHER, BasinOutcome.UNDECIDED)
            assert np.max(np.abs(end - run.final_state)) < 1e-7
        else:
            assert run.fell and o in (BasinOutcome.FELL_BACKWARDS, BasinOutcome.FELL_HIP)


def test_the_gait_is_in_its_basin_and_falls_are_classified():
    problem = load("problems/goswami.toml")
    gait = solve(problem)
    on_gait = gait_points(gait)
    states = np.array([gait.state0, gait.state0 * [1, 1, 0.4, 1]])
    outcome, _, steps, _ = simulate_batch(problem, states, gait.stance0, on_gait, BasinSettings())
    assert outcome[0] == BasinOutcome.CONVERGED and steps[0] == 1
    assert outcome[1] == BasinOutcome.FELL_BACKWARDS   # far too slow: it rolls back


def test_past_the_period_doubling_the_walker_finds_the_period_two_attractor():
    """Goswami walker at 4.5 deg (period doubling at 4.39 deg): the period-one gait is
    unstable; starts near it (an even grid: the gait itself is not a grid point) end on
    another attractor of period 2."""
    problem = load("problems/goswami.toml", {"slope_deg": 4.5})
    gait = solve(problem, OrbitSettings(period=1))
    assert gait.converged and not gait.stable
    result = basin(gait, BasinSettings(grid=4, steps=150, span=(0.002, 0.01)))
    assert np.all(result.outcome == BasinOutcome.OTHER) and np.all(result.period == 2)


def test_an_unstable_gait_has_no_basin_area():
    """An odd grid puts the unstable period-one gait itself at the centre (a new user's
    trial: area 0.0123 from that point alone, 'converged' at its first heel strike): no
    walk converges onto an unstable gait, the centre, still on it after 60 steps, is
    undecided, and the walks around it end on the period-two attractor."""
    problem = load("problems/goswami.toml", {"slope_deg": 4.5})
    gait = solve(problem, OrbitSettings(period=1))
    assert gait.converged and not gait.stable
    result = basin(gait, BasinSettings(grid=3, steps=60, span=(0.002, 0.01)))
    assert result.area == 0.0 and result.outcome[1, 1] == BasinOutcome.UNDECIDED
    others = np.delete(result.outcome.ravel(), 4)
    assert np.all(others == BasinOutcome.OTHER) and np.all(np.delete(result.period.ravel(), 4) == 2)


def test_dask_chunks_give_the_serial_basin_bit_for_bit():
    from distributed import Client

    from gaitopt.batch.sweeps import local_cluster

    gait = solve(load("problems/goswami.toml"))
    settings = BasinSettings(grid=6, steps=15, chunk=9)
    serial = basin(gait, settings)
    cluster = local_cluster(2)
    client = Client(cluster)
    try:
        parallel = basin(gait, settings, client)
    finally:
        client.close()
        cluster.close()
    np.testing.assert_array_equal(serial.outcome, parallel.outcome)
    np.testing.assert_array_equal(serial.steps_taken, parallel.steps_taken)
    assert 0 < serial.area < 1


@pytest.mark.parametrize("workers", [0, 2])
def test_ctrl_c_stops_a_basin(workers, capfd):
    """A new user's trial: Ctrl-C did not stop `gaitopt basin` (213 s after the signal it
    finished and then exited 130), and with workers an early one printed Dask's tracebacks
    (a Ctrl-C inside `client.gather`).  Now the batched walk checks for it at every time
    step, and the wait on the workers takes it at once."""
    import os
    import signal
    import threading

    from distributed import Client

    from gaitopt.base import interrupts
    from gaitopt.batch.sweeps import local_cluster

    gait = solve(load("problems/goswami.toml"))
    settings = BasinSettings(grid=41, steps=40)   # minutes of work, serial or on two workers
    cluster = local_cluster(workers) if workers else None
    client = Client(cluster) if workers else None
    timer = threading.Timer(2.0, os.kill, (os.getpid(), signal.SIGINT))
    try:
        with pytest.raises(KeyboardInterrupt) as raised:
            with interrupts.deferred():
                timer.start()
                basin(gait, settings, client)
    finally:
        timer.cancel()
        if client is not None:
            client.close()
            cluster.close()
    # Not the late interrupt `deferred` raises when the work ran to its end.
    assert not isinstance(raised.value, interrupts.LateInterrupt)
    assert "Traceback" not in capfd.readouterr().err


def test_basin_command(capsys, tmp_path):
    plot = tmp_path / "basin.png"
    code = cli.main(["basin", "problems/goswami.toml", "--grid", "4", "--steps", "10", "--json", "--plot", str(plot)])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and 0 <= out["area"] <= 1 and sum(out["counts"].values()) == 16 and plot.stat().st_size > 0
    # The slice itself: axes spanning the default half-widths about the gait's point, an
    # outcome per state (rows along axis_y) that the counts add up.
    assert out["plane"] == ["stance_angle", "stance_rate"]
    for axis, centre, half in [(out["axis_x"], out["gait_point"][0], 0.1), (out["axis_y"], out["gait_point"][1], 0.5)]:
        assert len(axis) == 4 and axis[0] == pytest.approx(centre - half) and axis[-1] == pytest.approx(centre + half)
    flat = [name for row in out["outcome"] for name in row]
    assert len(out["outcome"]) == 4 and {k: flat.count(k) for k in out["counts"]} == out["counts"]
    assert np.shape(out["steps_taken"]) == np.shape(out["attractor_period"]) == (4, 4)
    assert cli.main(["basin", "problems/goswami.toml", "--plane", "stance_angle,elbow"]) == 2
    assert "elbow" in capsys.readouterr().err


def test_basin_area_is_a_sweep_descriptor(tmp_path):
    from gaitopt.batch.sweep_files import load_sweep
    from gaitopt.batch.tasks import run_batch

    path = tmp_path / "basins.toml"
    path.write_text('base = "problems/../problems/goswami.toml"\ntask = "basin"\n[task_options]\ngrid = 4\n'
                    'steps = 10\n[[vary]]\nkey = "slope_deg"\nvalues = [3.0, 3.5]\n'.replace(
                        "problems/../problems", str((__import__("pathlib").Path(__file__).resolve().parents[2]
                                                     / "problems").resolve())))
    sweep = load_sweep(path)
    rows = run_batch(list(sweep.points), sweep.task, sweep.options)
    assert all(r["status"] == "converged" and 0 <= r["basin_area"] <= 1 for r in rows)


def test_the_slice_holds_post_impact_states_only():
    """A new user's trial: the slice in stance angle held the swing angle at the gait's, so
    that its states had the trailing foot 14.6 mm (stance -0.05 rad) or 31.5 mm (-0.1 rad)
    below the slope, which no heel strike leaves (`simulate --state` refuses them).  The
    swing angle is now solved: for point feet and equal legs it is minus the stance angle
    (the feet symmetric about the hip's foot point); the roll-over walker's trailing foot
    is on the slope to the secant's tolerance.  A pose no leg reaches (a shorter swing leg
    under a vertical stance leg) has none; both angles in the plane are refused."""
    from gaitopt.hybrid.ground_contact import swing_foot_height, trailing_foot_on_slope
    from gaitopt.periodic.basins import post_impact_states

    for name in ("goswami", "rollover_gain08"):
        problem = load(f"problems/{name}.toml")
        gait = solve(problem)
        states = gait.state0 + np.array([[d, 0.0, r, 0.0] for d in (-0.1, -0.05, 0.05, 0.1) for r in (-0.3, 0.3)])
        posed, ok = post_impact_states(gait, states, ("stance_angle", "stance_rate"))
        assert ok.all() and np.array_equal(posed[:, [0, 2, 3]], states[:, [0, 2, 3]])
        for x in posed:
            assert abs(swing_foot_height(problem, x, gait.stance0)) < 1e-12
        if name == "goswami":
            assert np.allclose(posed[:, 1], -posed[:, 0], rtol=0, atol=1e-12)
    short_swing = loads('slope_deg = 3.0\nhip_mass = 10.0\nfirst_stance = "long"\n'
                        '[legs.long]\nmass = 5.0\nlength = 1.0\ncom_from_ankle = 0.5\n'
                        '[legs.short]\nmass = 5.0\nlength = 0.9\ncom_from_ankle = 0.45\n')
    assert trailing_foot_on_slope(short_swing, [0.0, 0.0, 1.0, 0.0], 0, 1) is None
    # a stance leg past the normal: the foot on the slope at minus its angle is ahead of it,
    # a pose before a heel strike, none after one
    goswami = load("problems/goswami.toml")
    assert trailing_foot_on_slope(goswami, [0.03, -0.27, 1.0, 0.3], 0, 1) is None
    # an outside trial: from the gait's swing angle the secant found the legs together for a
    # stance angle >= 0 (the trailing foot on the stance foot) and nothing at -1.2 rad
    assert trailing_foot_on_slope(goswami, [0.1, 0.27, 1.0, 0.3], 0, 1) is None
    assert trailing_foot_on_slope(goswami, [-1.2, 0.27, 1.0, 0.3], 0, 1)[1] == pytest.approx(1.2, abs=1e-12)
    assert trailing_foot_on_slope(goswami, [0.3, -0.2, 1.0, 0.3], 0, 0) is None
    gait = solve(load("problems/goswami.toml"))
    # a slice of no post-impact state at all (a third trial: an internal error)
    empty = basin(gait, BasinSettings(grid=2, steps=5, plane=("stance_angle", "swing_rate"), span=(1.5, 0.1)))
    assert np.all(empty.outcome == BasinOutcome.NO_POSE) and empty.area == 0.0
    with pytest.raises(ValueError, match="both leg angles"):
        basin(gait, BasinSettings(grid=2, plane=("stance_angle", "swing_angle")))


def test_a_walk_closing_in_slowly_on_the_gait_is_no_other_attractor():
    """An outside trial: the mid amputee's stride (multiplier 0.9985) from a state of a basin
    slice repeated with period 4 to the tolerance after 40 steps and was called another
    attractor, though 600 steps of the event-resolved simulation close in on the stride at
    its multiplier.  A repeating walk whose distance to the gait falls every period is
    undecided; past the Goswami walker's doubling the period-2 walks are still other."""
    problem = load("problems/amputee_mid.toml")
    gait = solve(problem)
    state = np.array([[-0.30896224, 0.41599892, 1.18592129, -0.43219975]])
    outcome, period, _, _ = simulate_batch(problem, state, gait.stance0, gait_points(gait), BasinSettings())
    assert outcome[0] == BasinOutcome.UNDECIDED and period[0] == 0
    long = simulate(problem, state[0], 200, stance=gait.stance0)
    first, last = (np.max(np.abs(np.array(long.steps[k].state_after) - gait.steps[0].state_start))
                   for k in (41, 199))
    assert last < first   # closing in (its multiplier per stride: 0.9985)
