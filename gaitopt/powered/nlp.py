"""The trajectory-optimisation NLP of a powered gait, solved by Ipopt
(docs/theory/powered-walking.md).

Unknowns: the powered system's w (scaled: states as they are, durations in pendulum
times, torques in M g L (the hip's in m_leg g L), impulses in M sqrt(g L)) and one slack per work term.  The
positive part of a work term W is the slack s with s >= W, s >= 0 (at the optimum
s = max(W, 0)), which keeps the NLP smooth.  Parameters: the walker's parameter
vector and the targets (speed, step length, step period), so one NLP serves a whole
continuation in a target or a parameter.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from gaitopt.base.ipopt_watch import IpoptWatch
from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.model.walker import BODY_SIZE, GRAVITY, HIP_MASS, STANCE_MASS, SWING_MASS
from gaitopt.periodic.settings import GaitError, OrbitSettings
from gaitopt.powered.actuators import Actuator, PoweredSettings, Symmetry, WorkObjective

TARGETS = ("speed", "step_length", "step_period")
CLEARANCE_MARGIN = 1e-4
"""The swing foot's least height (shorter-leg lengths) at the clearance points (`PoweredNLP`)."""
def required_height(gap, clearance: float, shorter: float, min_gap: float, tanh=np.tanh):
    """The swing foot's least height (m) at a clearance point `gap` ahead of the stance
    contact: `clearance` (plus the margin) reached smoothly over `CLEARANCE_RAMP` ahead of
    the heel-strike gap (`tanh`: numpy's or CasADi's)."""
    return (clearance + CLEARANCE_MARGIN * shorter) * tanh((gap - min_gap) / (CLEARANCE_RAMP * shorter))


NORMAL_FORCE_MARGIN = 0.01
"""The least normal force of the ground on the stance foot at the NLP's substeps, in body
weights (a torque that pulls the foot off the ground is no walk of the model)."""


STRIKE_RATE_MARGIN = 1e-4
"""The least speed (leg lengths per pendulum time) at which the swing foot comes down onto
the slope at heel strike: a foot that touches it tangentially, or rises onto it, strikes
no heel in the independent simulation."""


IMPACT_NORMAL_MARGIN = 1e-3
"""The least normal component of the ground's impulse on the leading foot at a heel strike,
in units of M sqrt(g L) (the momentum of the walker at a pendulum's speed), where the NLP
asks for it (`landing`)."""


FRICTION_MARGIN = 0.01
"""The share of the friction coefficient the NLP leaves unused (`friction_cone`), so that
the friction the feet need between its substeps stays within it."""


CLEARANCE_RAMP = 0.05
"""How far ahead of the heel-strike gap (in shorter-leg lengths) the swing clearance is
reached (a tanh ramp)."""


def scales(system, problem) -> np.ndarray:
    """The scale of every unknown of w (module docstring; hip torques in m_leg g L)."""
    length = max(leg.length for leg in problem.legs)
    time = np.sqrt(length / problem.gravity)
    torque = problem.total_mass * problem.gravity * length
    # The hip torque swings a leg: its scale is the leg's weight times length (a light leg
    # of the simplest walking model needs a tiny torque for a large swing).
    swing = max(leg.mass for leg in problem.legs) * problem.gravity * length
    out = np.ones(system.n_w)
    for *_, cols in system.interval_columns():
        out[cols.duration] = time
        out[cols.controls] = [swing if a is Actuator.HIP else torque for a in system.torques]
    for col in system.impulse_columns:
        if col is not None:
            out[col] = problem.total_mass * np.sqrt(problem.gravity * length)
    if system.spring_column is not None:
        out[system.spring_column] = swing
    return out


class PoweredNLP:
    """The NLP of one powered system and settings structure (built once, solved often)."""

    def __init__(self, system, problem, settings: PoweredSettings, ahead: tuple[int, ...], pressed: bool = False,
                 descending: bool = False, landing: bool = False):
        self.system = system
        w_hat = ca.MX.sym("w", system.n_w)
        self.scale = scales(system, problem)
        w = w_hat * self.scale
        p = ca.MX.sym("p", system.n_params + len(TARGETS))
        params, targets = p[:system.n_params], p[system.n_params:]

        def of(expression):   # an expression of the system's (w, p) at the scaled unknowns
            return ca.substitute([expression], [system.w_symbol, system.p_symbol], [w, params])[0]

        body = params[:BODY_SIZE]
        weight = body[GRAVITY] * (body[HIP_MASS] + body[STANCE_MASS] + body[SWING_MASS])
        work_unit = weight * max(leg.length for leg in problem.legs)
        terms = [(a, of(term)) for step in system.steps for a in system.working for term in step.work[a]]
        slack = ca.MX.sym("s", len(terms))     # positive work, in units of M g L
        steps = len(system.plan)
        positive = work_unit * ca.sum1(slack) / steps if terms else ca.MX(0)
        descriptors = of(system.descriptors)
        period = ca.sum2(descriptors[0, :]) / steps
        length = ca.sum2(descriptors[2, :]) / steps
        torque_sq = sum(of(step.torque_squared) for step in system.steps) / steps
        if system.push_off:
            torque_sq = torque_sq + sum(w[c] ** 2 for c in system.impulse_columns) / (steps * period)
        # The regularisation: each control squared in its own scale, weighted by its own work
        # scale (a torque scale times 1 rad; an impulse scale times sqrt(g L)).
        time_unit = float(np.sqrt(max(leg.length for leg in problem.legs) / problem.gravity))
        controls = [self.scale[c] * w_hat[c] ** 2 * w_hat[cols.duration] for *_, cols in system.interval_columns()
                    for c in cols.controls]
        controls += [self.scale[c] * time_unit * problem.gravity * w_hat[c] ** 2
                     for c in system.impulse_columns if c is not None]
        regular = settings.regularisation * sum(controls) / steps if controls else 0
        if settings.objective is WorkObjective.POSITIVE_WORK:
            f = positive + regular
        elif settings.objective is WorkObjective.COST_OF_TRANSPORT:
            f = (positive + regular) / (weight * length)
        else:
            f = torque_sq + regular
        g = [of(system.equations), of(system.spacing)]
        lbg = [np.zeros(system.equations.size1() + system.spacing.size1())]
        ubg = [lbg[0]]
        min_gap = min_heel_strike_gap(problem, OrbitSettings().simulation)
        # The swing foot above the ground where it is ahead of the stance contact, by a
        # clearance that grows smoothly with the distance ahead (0 at the heel-strike gap,
        # `swing_clearance` a ramp further): a requirement on the motion, not on the grid.
        shorter = min(leg.length for leg in problem.legs)
        clearance = settings.swing_clearance
        nodes = system.node_clearances[:, list(ahead)] if ahead else ca.MX(2, 0)
        # (A margin of 1e-4 leg lengths keeps the foot off the ground between the points too.)
        lift = nodes[0, :] - required_height(nodes[1, :], clearance, shorter, min_gap, ca.tanh)
        # With `pressed`: the stance foot pressed on the ground at the Runge-Kutta substeps, by a
        # margin that keeps it pressed between them (the independent simulation checks it
        # throughout).  Only asked for where an optimum without it lifts the foot off: on the
        # nearly massless legs of the simplest walker the constraint's huge gradients stall Ipopt.
        force = (system.normal_reactions / (problem.total_mass * problem.gravity) - NORMAL_FORCE_MARGIN
                 if pressed else ca.MX(0, 1))
        # With `descending`: the swing foot coming down onto the slope at each heel strike.
        # Only asked for where an optimum without it rises onto the slope (it changes Ipopt's
        # path: one of Kuo's stance-torque optima ran to the iteration limit with it).
        coming_down = (-system.strike_rates / np.sqrt(problem.gravity * shorter) - STRIKE_RATE_MARGIN
                       if descending else ca.MX(0, 1))
        # With `landing`: each collision pressing the leading foot on the ground.  Only asked
        # for where an optimum without it would need the ground to pull (a push-off that
        # launches the walker), so that the optima that do not are found as before.
        pressing = (system.impact_normals / (problem.total_mass * np.sqrt(problem.gravity * shorter))
                    - IMPACT_NORMAL_MARGIN if landing else ca.MX(0, 1))
        # With the problem's friction_coefficient: the ground's force on the stance foot at the
        # substeps, the collision's impulse on the leading foot and the push on the trailing one
        # inside the friction cone (|F_t| <= mu F_n, which keeps F_n >= 0 too), by a margin that
        # holds between the substeps (the independent simulation checks it throughout).
        cone = friction_cone(system, problem, shorter) if problem.friction_coefficient is not None else ca.MX(0, 1)
        ineq = of(ca.vertcat(system.gaps, system.phase_margins, lift.T, force, coming_down, pressing, cone))
        n_gap = system.gaps.size1()
        g.append(ineq)
        lbg.append(np.concatenate([np.full(n_gap, min_gap), np.zeros(ineq.size1() - n_gap)]))
        ubg.append(np.full(ineq.size1(), np.inf))
        if terms:
            g.append(slack - ca.vertcat(*[t for _, t in terms]) / work_unit)
            lbg.append(np.zeros(len(terms)))
            ubg.append(np.full(len(terms), np.inf))
        self.targets = tuple(name for name in TARGETS if getattr(settings, name) is not None)
        target_expr = {"speed": length / period - targets[0], "step_length": length - targets[1],
                       "step_period": period - targets[2]}
        for name in self.targets:
            g.append(target_expr[name])
            lbg.append([0.0])
            ubg.append([0.0])
        if settings.symmetry is not None and steps > 1:
            row = 0 if settings.symmetry is Symmetry.STEP_PERIOD else 1
            g.append((descriptors[row, 1:] - descriptors[row, :-1]).T)
            lbg.append(np.zeros(steps - 1))
            ubg.append(np.zeros(steps - 1))
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        equalities = int(np.sum(self.lbg == self.ubg))
        if equalities > system.n_w:
            raise GaitError(f"targets {', '.join(self.targets)}: more than the actuators' freedom allows "
                            f"({equalities} equations for {system.n_w} unknowns)")
        self.n_slack = len(terms)
        stance_legs = [problem.legs[step.stance].name for step in system.plan]
        self.lbx, self.ubx = self._bounds(system, settings, stance_legs)
        nlp = {"x": ca.vertcat(w_hat, slack), "p": p, "f": f, "g": ca.vertcat(*g)}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "show_eval_warnings": False,
                "calc_lam_p": False, "ipopt.tol": settings.tol, "ipopt.constr_viol_tol": settings.tol * 1e-2,
                "ipopt.max_iter": settings.max_iter, "ipopt.mu_strategy": "adaptive",
                "ipopt.hessian_approximation": "limited-memory"}
        # A Ctrl-C (under `interrupts.deferred`) stops Ipopt at its next iteration.
        self.stop = IpoptWatch("stop_on_interrupt", nlp["x"].size1(), nlp["g"].size1(), p.size1())
        opts["iteration_callback"] = self.stop
        opts.update(settings.options)
        self.solver = ca.nlpsol("powered", "ipopt", nlp, opts)

    def _bounds(self, system, settings: PoweredSettings, stance_legs: list[str]):
        """Bounds of w and the slacks: the settings' limits, the push-off torque's window, and
        no push-off or stance torque on an unpowered leg's steps (its push-off ends its stance)."""
        lbx = np.full(system.n_w, -np.inf)
        ubx = np.full(system.n_w, np.inf)
        limit = {Actuator.HIP: settings.max_hip_torque, Actuator.STANCE_TORQUE: settings.max_stance_torque,
                 Actuator.PUSH_OFF_TORQUE: settings.max_push_off_torque}
        for k, j, i, cols in system.interval_columns():
            lbx[cols.duration] = 0.0
            phases = system.columns[k]
            last = j + 1 == len(phases)
            window = last and i >= len(phases[j]) * (1 - settings.push_off_fraction) - 1e-9
            off = stance_legs[k] in settings.unpowered_legs
            for a, c in zip(system.torques, cols.controls):
                bound = limit[a] / self.scale[c]
                if off and a is not Actuator.HIP:
                    lbx[c] = ubx[c] = 0.0
                elif a is Actuator.PUSH_OFF_TORQUE:
                    lbx[c], ubx[c] = 0.0, (bound if window else 0.0)
                else:
                    lbx[c], ubx[c] = -bound, bound
        for k, c in enumerate(system.impulse_columns):
            if c is not None:
                off = stance_legs[k] in settings.unpowered_legs
                lbx[c], ubx[c] = 0.0, 0.0 if off else settings.max_push_off / self.scale[c]
        if system.spring_column is not None:
            lbx[system.spring_column] = 0.0
        lbx = np.concatenate([lbx, np.zeros(self.n_slack)])
        ubx = np.concatenate([ubx, np.full(self.n_slack, np.inf)])
        return lbx, ubx

    def solve(self, w0, p, targets: dict):
        """(w, stats, objective) from the start w0 at parameters p and the targets."""
        target_values = [targets.get(name) or 0.0 for name in TARGETS]
        x0 = np.concatenate([np.asarray(w0) / self.scale, np.zeros(self.n_slack)])
        pv = np.concatenate([p, target_values])
        sol = self.solver(x0=x0, p=pv, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        # Ipopt may end a bound's relaxation (bound_relax_factor, 1e-8) beyond it: a push-off
        # of -2.6e-10 N s was refused as a pull on the ground (an outside trial).
        x = np.clip(np.array(sol["x"], dtype=float).ravel(), self.lbx, self.ubx)
        return x[:self.system.n_w] * self.scale, self.solver.stats(), float(sol["f"])


def friction_cone(system, problem, shorter: float) -> ca.MX:
    """mu' F_n -+ F_t >= 0 (scaled) for the stance foot's force at every substep, the leading
    foot's impulse at every heel strike and, with a push-off, the trailing foot's push, with
    mu' the problem's friction_coefficient less `FRICTION_MARGIN` of it."""
    grip = problem.friction_coefficient * (1 - FRICTION_MARGIN)
    weight = problem.total_mass * problem.gravity
    momentum = problem.total_mass * np.sqrt(problem.gravity * shorter)
    rows = []
    for tangential, normal, unit in [(system.tangential_reactions, system.normal_reactions, weight),
                                     (system.impact_tangentials, system.impact_normals, momentum)]:
        rows += [(grip * normal - tangential) / unit, (grip * normal + tangential) / unit]
    if system.push_off:
        rows += [(grip * system.pushes[1, :] - system.pushes[0, :]).T / momentum,
                 (grip * system.pushes[1, :] + system.pushes[0, :]).T / momentum]
    return ca.vertcat(*rows)


@functools.lru_cache(maxsize=8)
def powered_nlp(system, problem, settings: PoweredSettings, ahead: tuple[int, ...],
                pressed: bool = False, descending: bool = False, landing: bool = False) -> PoweredNLP:
    """The (cached) NLP: building Ipopt's structures costs more than a warm solve."""
    return PoweredNLP(system, problem, settings, ahead, pressed, descending, landing)
