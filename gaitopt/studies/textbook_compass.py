"""The compass gait the way a Python user writes it from a textbook (the baseline of
`gaitopt bench`, issue 19): Goswami et al. (1998) and Garcia et al. (1998) by hand.

Point masses m_H at the hip and m on each leg (a from the foot, b = L - a from the
hip), point feet, on a slope phi.  Angles from the slope normal, positive in the
walking direction, each leg's angle that of its foot-to-hip vector (gaitopt's
convention, so the states compare directly).  The swing dynamics from the
Lagrangian; heel strike by conservation of angular momentum (the whole walker about
the new contact, the old stance leg about the hip); the step by scipy `solve_ivp`
(DOP853, rtol 1e-10) with the heel strike as a terminal event; the gait by
`scipy.optimize.fsolve` on the post-impact section (stance angle, both rates; the
swing angle is minus the stance angle there) from a rough guess; the multipliers
from a central-difference Jacobian of that return map.  Nothing of gaitopt's own
model or simulator is used: it is also an independent check of the gait
(tests/studies/test_textbook_compass.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

RTOL = 1e-10
ATOL = 1e-12


@dataclass(frozen=True)
class Compass:
    """The walker's numbers: masses (kg), lengths (m), slope (rad), gravity (m/s^2)."""

    hip_mass: float
    mass: float
    length: float
    a: float
    slope: float
    gravity: float

    @property
    def b(self) -> float:
        return self.length - self.a

    @classmethod
    def of(cls, problem) -> "Compass":
        """The numbers of a gaitopt problem with identical point-foot legs."""
        leg = problem.legs[0]
        return cls(problem.hip_mass, leg.mass, leg.length, leg.com_from_ankle, problem.slope, problem.gravity)


def swing(c: Compass, x: np.ndarray) -> np.ndarray:
    """d/dt [stance, swing, stance rate, swing rate] in single support."""
    t1, t2, w1, w2 = x
    m, mh, L, a, b, g = c.mass, c.hip_mass, c.length, c.a, c.b, c.gravity
    c12, s12 = np.cos(t1 - t2), np.sin(t1 - t2)
    mass_matrix = np.array([[mh * L**2 + m * a**2 + m * L**2, -m * L * b * c12],
                            [-m * L * b * c12, m * b**2]])
    forces = -np.array([-m * L * b * s12 * w2**2 - (mh * L + m * a + m * L) * g * np.sin(t1 + c.slope),
                        m * L * b * s12 * w1**2 + m * b * g * np.sin(t2 + c.slope)])
    return np.concatenate([[w1, w2], np.linalg.solve(mass_matrix, forces)])


def _cross(r, v) -> float:
    return r[0] * v[1] - r[1] * v[0]


def heel_strike(c: Compass, x: np.ndarray) -> np.ndarray:
    """The post-impact state: the legs swap roles, the rates from the two angular momenta."""
    t1, t2, w1, w2 = x
    L, a, b = c.length, c.a, c.b

    def e(theta):          # d/dtheta of (sin, cos): the direction of a leg's velocity
        return np.array([np.cos(theta), -np.sin(theta)])

    def unit(theta):
        return np.array([np.sin(theta), np.cos(theta)])

    hip = L * unit(t1)
    contact = hip - L * unit(t2)
    masses = (c.hip_mass, c.mass, c.mass)
    before = (hip, a * unit(t1), hip - b * unit(t2))
    velocities = (L * w1 * e(t1), a * w1 * e(t1), L * w1 * e(t1) - b * w2 * e(t2))
    momentum_contact = sum(m * _cross(r - contact, v) for m, r, v in zip(masses, before, velocities))
    momentum_hip = c.mass * _cross(before[1] - hip, velocities[1])

    def momenta(r1, r2):   # the post-impact angular momenta for new rates (r1, r2), linear in them
        n1, n2 = t2, t1
        v_hip = L * r1 * e(n1)
        v_stance = a * r1 * e(n1)
        v_swing = v_hip - b * r2 * e(n2)
        positions = (hip, contact + a * unit(n1), hip - b * unit(n2))
        about_contact = sum(m * _cross(r - contact, v) for m, r, v in
                            zip(masses, positions, (v_hip, v_stance, v_swing)))
        return np.array([about_contact, c.mass * _cross(positions[2] - hip, v_swing)])

    matrix = np.column_stack([momenta(1.0, 0.0), momenta(0.0, 1.0)])
    rates = np.linalg.solve(matrix, [momentum_contact, momentum_hip])
    return np.array([t2, t1, rates[0], rates[1]])


def step(c: Compass, x0: np.ndarray, horizon: float = 5.0) -> tuple[np.ndarray, float]:
    """One step from a post-impact state: (the next post-impact state, the step period).
    In two legs of integration, so that the start (where the feet are together too) and
    the swing foot's pass through the slope at mid-stance (scuffing, ignored as in the
    textbooks) are not taken for the heel strike: to the stance leg's upright, then to
    the heel strike (stance + swing angle rising through 0: the swing foot, ahead and
    swinging back, meets the slope)."""
    def upright(t, x):
        return x[0]
    upright.terminal, upright.direction = True, 1

    def strike(t, x):
        return x[0] + x[1]
    strike.terminal, strike.direction = True, 1

    def f(t, x):
        return swing(c, x)

    first = solve_ivp(f, (0, horizon), x0, method="DOP853", rtol=RTOL, atol=ATOL, events=upright)
    if first.status != 1:
        raise RuntimeError("the stance leg never reaches the upright")
    t_mid, x_mid = first.t_events[0][0], first.y_events[0][0]
    second = solve_ivp(f, (t_mid, t_mid + horizon), x_mid, method="DOP853", rtol=RTOL, atol=ATOL, events=strike)
    if second.status != 1:
        raise RuntimeError("no heel strike")
    return heel_strike(c, second.y_events[0][0]), float(second.t_events[0][0])


def return_map(c: Compass, z: np.ndarray) -> np.ndarray:
    """The step on the post-impact section z = (stance angle, stance rate, swing rate)."""
    x, _ = step(c, np.array([z[0], -z[0], z[1], z[2]]))
    return np.array([x[0], x[2], x[3]])


@dataclass(frozen=True)
class TextbookGait:
    state0: np.ndarray
    step_period: float
    multipliers: np.ndarray


def solve_textbook(c: Compass, guess=(-0.25, 1.0, 0.3), delta: float = 1e-6) -> TextbookGait:
    """The period-1 gait by fsolve on the section from `guess`, its multipliers by
    central differences of the return map (step `delta`)."""
    z, _, found, message = fsolve(lambda z: return_map(c, z) - z, np.array(guess, dtype=float),
                                  full_output=True, xtol=1e-12)
    if found != 1:
        raise RuntimeError(f"fsolve: {message}")
    jacobian = np.column_stack([(return_map(c, z + delta * e) - return_map(c, z - delta * e)) / (2 * delta)
                                for e in np.eye(3)])
    x0 = np.array([z[0], -z[0], z[1], z[2]])
    _, period = step(c, x0)
    multipliers = np.linalg.eigvals(jacobian)
    return TextbookGait(x0, period, multipliers[np.argsort(-np.abs(multipliers))])
