"""Measured walking trials: stance phases, the centre of pressure and the roll-over
shape in the shank frame (thesis Section 5.2, eq 5.1).

A trial file is text: one header line of column names (a leading `%` or `#` is
ignored), then one row of numbers per sample, separated by whitespace or commas;
`NaN` (or an empty CSV field) marks a missing sample.  Columns are found by
name; each quantity accepts a generic name or the name used by the CSU human gait
data set (Moore et al. 2015; `tests/data/csu-hmc-gait2d/`):

=============  ===========================  =============  =====
quantity       generic names                CSU names      unit
=============  ===========================  =============  =====
time           time                         TimeStamp      s
knee x, y      knee_x, knee_y               RLEK.PosX/Y    m
ankle x, y     ankle_x, ankle_y             RLM.PosX/Y     m
hip x, y       hip_x, hip_y (optional)      RGTRO.PosX/Y   m
heel x, y      heel_x, heel_y (optional)    RHEE.PosX/Y    m
toe x, y       toe_x, toe_y (optional)      RMT5.PosX/Y    m
force x, y     force_x, force_y             FP2.ForX/Y     N
moment z       moment_z                     FP2.MomZ       N m
cop x          cop_x (instead of moment_z)  -              m
=============  ===========================  =============  =====

X is forward, Y up, the force plate's surface at Y = `plate_height` (0 by
default) in the markers' frame, and the moment is about the frame's z axis
(X to Y), so the centre of pressure is X_cop = (M_z + Y_plate F_x) / F_y.

The roll-over shape (eq 5.1) is the centre of pressure in the shank frame:
origin at the ankle marker, y along the shank towards the knee marker, x
forward, sampled while the foot is in stance.  A sample with a missing marker or
force is left out (and counted), never interpolated; the optional low-pass
filter (zero-lag Butterworth) runs only over the gap-free runs of a signal.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class TrialError(ValueError):
    """A trial file that cannot be read as a walking trial; names the file and the problem."""

    def __init__(self, source, message: str):
        super().__init__(f"{source}: {message}")
        self.source = str(source)


COLUMNS: dict[str, tuple[str, ...]] = {
    "time": ("time", "TimeStamp"),
    "knee_x": ("knee_x", "RLEK.PosX"), "knee_y": ("knee_y", "RLEK.PosY"),
    "ankle_x": ("ankle_x", "RLM.PosX"), "ankle_y": ("ankle_y", "RLM.PosY"),
    "hip_x": ("hip_x", "RGTRO.PosX"), "hip_y": ("hip_y", "RGTRO.PosY"),
    "heel_x": ("heel_x", "RHEE.PosX"), "heel_y": ("heel_y", "RHEE.PosY"),
    "toe_x": ("toe_x", "RMT5.PosX"), "toe_y": ("toe_y", "RMT5.PosY"),
    "force_x": ("force_x", "FP2.ForX"), "force_y": ("force_y", "FP2.ForY"),
    "moment_z": ("moment_z", "FP2.MomZ"), "cop_x": ("cop_x",),
}
"""Each quantity and the column names it is read from (first match wins)."""

STANDARD_GRAVITY = 9.80665  # m/s^2, to express forces in body weights

REQUIRED = ("time", "knee_x", "knee_y", "ankle_x", "ankle_y", "force_x", "force_y")
OPTIONAL_MARKERS = ("hip", "heel", "toe")


@dataclass(frozen=True)
class Trial:
    """A measured trial, SI units, one row per sample (NaN where missing)."""

    source: str
    time: np.ndarray
    knee: np.ndarray            # (n, 2)
    ankle: np.ndarray           # (n, 2)
    force: np.ndarray           # (n, 2): horizontal, vertical ground reaction force on the foot
    cop_x: np.ndarray           # (n,): centre of pressure along the plate (NaN below the stance threshold)
    plate_height: float = 0.0   # Y of the plate's surface (m)
    markers: dict = field(default_factory=dict)  # optional "hip", "heel", "toe": (n, 2)

    @property
    def sample_time(self) -> float:
        return float(np.median(np.diff(self.time)))


class ShapeEnd(enum.Enum):
    """Where the roll-over shape of a stance ends."""

    SECOND_FORCE_PEAK = "second_force_peak"
    """The vertical force's peak in the second half of stance: about opposite heel
    contact, where Hansen et al. (2004) end the roll-over shape; after it the foot
    pivots on the toe, the centre of pressure stops and the shank turns over it."""
    STANCE_END = "stance_end"
    """The last sample above the stance threshold."""


@dataclass(frozen=True)
class TrialSettings:
    """How a trial is read, cut into stance phases and its roll-over shape selected."""

    stance_threshold: float = 50.0
    """Vertical force (N) above which the foot is in stance (the data set's README: ~50 N)."""
    plate_height: float = 0.0
    """Y of the force plate's surface in the marker frame (m)."""
    filter_cutoff: float | None = None
    """Low-pass cutoff (Hz) of a 4th-order zero-lag Butterworth filter on markers and
    forces; None: unfiltered."""
    min_stance_samples: int = 10
    """A stance phase shorter than this is noise, not a step."""
    min_load: float = 0.2
    """Roll-over shape samples need a vertical force of at least this fraction of body
    weight: the centre of pressure is M / F, its error grows as 1 / F."""
    shape_end: ShapeEnd = ShapeEnd.SECOND_FORCE_PEAK

    def __post_init__(self):
        if not self.stance_threshold > 0:
            raise ValueError(f"TrialSettings.stance_threshold = {self.stance_threshold!r}: must be > 0 N")
        if not 0 <= self.min_load < 1:
            raise ValueError(f"TrialSettings.min_load = {self.min_load!r}: must be in [0, 1) of body weight")
        if self.filter_cutoff is not None and not self.filter_cutoff > 0:
            raise ValueError(f"TrialSettings.filter_cutoff = {self.filter_cutoff!r}: must be > 0 Hz or None")


def _header_and_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()   # a spreadsheet's byte-order mark is no name
    except OSError as error:
        raise TrialError(path, f"cannot read the trial: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise TrialError(path, f"not UTF-8 text (byte {error.object[error.start]:#04x} at offset "
                         f"{error.start}): a trial is a text table") from None
    lines = [line for line in lines if line.strip()]
    if not lines:
        raise TrialError(path, "the file is empty")
    delimiter = "," if "," in lines[0] else None
    header = [name.strip() for name in lines[0].lstrip("%#").split(delimiter)]
    header = [name for name in header if name]
    rows = [[v.strip() for v in line.split(delimiter)] for line in lines[1:]]
    return header, rows


def _number(text: str) -> float:
    return math.nan if text in ("", "NaN", "nan", "NA") else float(text)


def read_trial(path, settings: TrialSettings = TrialSettings()) -> Trial:
    """Read a trial file (module docstring) and check it: required columns present,
    every row as long as the header, time strictly increasing."""
    path = Path(path)
    header, rows = _header_and_rows(path)
    index = {}
    for quantity, names in COLUMNS.items():
        given = [n for n in names if n in header]
        if len(given) > 1:   # which one is meant? (an outside trial: the first was taken without a word)
            raise TrialError(path, f"columns {' and '.join(given)} are both {quantity}: keep one")
        if given:
            index[quantity] = header.index(given[0])
    missing = [q for q in REQUIRED if q not in index]
    if "moment_z" not in index and "cop_x" not in index:
        missing.append("moment_z or cop_x")
    if missing:
        raise TrialError(path, "missing columns: " + ", ".join(
            f"{q} (one of {', '.join(COLUMNS.get(q, ('moment_z', 'cop_x')))})" for q in missing)
            + f"; the header has {', '.join(header)}")
    data = np.empty((len(rows), len(header)))
    for i, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise TrialError(path, f"line {i} has {len(row)} values, the header names {len(header)} columns")
        try:
            data[i - 2] = [_number(v) for v in row]
        except ValueError:
            raise TrialError(path, f"line {i}: not a number in {row!r}") from None
    time = data[:, index["time"]]
    if len(time) < 2 or not np.all(np.isfinite(time)):
        raise TrialError(path, "the time column needs at least two samples and no missing values")
    if np.any(np.diff(time) <= 0):
        bad = int(np.argmax(np.diff(time) <= 0))
        raise TrialError(path, f"time is not increasing: {time[bad]:g} s is followed by {time[bad + 1]:g} s "
                               f"(line {bad + 3})")

    def pair(name):
        return np.column_stack([data[:, index[f"{name}_x"]], data[:, index[f"{name}_y"]]])

    force = pair("force")
    if "moment_z" in index:
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = (data[:, index["moment_z"]] + settings.plate_height * force[:, 0]) / force[:, 1]
    else:
        cop = data[:, index["cop_x"]].copy()
    # Without load the centre of pressure is a ratio of noise: undefined.
    cop[~(force[:, 1] > settings.stance_threshold)] = math.nan
    markers = {name: pair(name) for name in OPTIONAL_MARKERS if f"{name}_x" in index and f"{name}_y" in index}
    trial = Trial(str(path), time, pair("knee"), pair("ankle"), force, cop, settings.plate_height, markers)
    return low_pass(trial, settings.filter_cutoff) if settings.filter_cutoff else trial


def _filter_runs(signal: np.ndarray, b, a) -> np.ndarray:
    """filtfilt over each NaN-free run long enough for it; other samples unchanged."""
    from scipy.signal import filtfilt

    out = signal.copy()
    finite = np.isfinite(signal)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], finite.astype(int), [0]])))
    pad = 3 * max(len(a), len(b))
    for start, stop in zip(edges[::2], edges[1::2]):
        if stop - start > pad:
            out[start:stop] = filtfilt(b, a, signal[start:stop])
    return out


def low_pass(trial: Trial, cutoff: float) -> Trial:
    """The trial with markers, forces and the centre of pressure low-pass filtered
    (4th-order Butterworth run forwards and backwards: zero lag) at `cutoff` Hz, over
    each run without missing samples (the centre of pressure: over each stance)."""
    from scipy.signal import butter

    nyquist = 0.5 / trial.sample_time
    if not cutoff < nyquist:
        raise TrialError(trial.source, f"filter cutoff {cutoff:g} Hz is not below the Nyquist frequency "
                                       f"{nyquist:g} Hz of the trial")
    b, a = butter(4, cutoff / nyquist)

    def filtered(xy):
        return np.column_stack([_filter_runs(xy[:, 0], b, a), _filter_runs(xy[:, 1], b, a)])

    return Trial(trial.source, trial.time, filtered(trial.knee), filtered(trial.ankle), filtered(trial.force),
                 _filter_runs(trial.cop_x, b, a), trial.plate_height,
                 {k: filtered(v) for k, v in trial.markers.items()})


# ---------------------------------------------------------------------------
# Stance phases and the roll-over shape
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Stance:
    """One complete stance phase: samples [start, stop) of the trial."""

    start: int
    stop: int
    time_start: float
    time_stop: float

    @property
    def duration(self) -> float:
        return self.time_stop - self.time_start


def stance_phases(trial: Trial, settings: TrialSettings = TrialSettings()) -> list[Stance]:
    """The complete stance phases: runs of vertical force above the threshold that begin
    and end inside the record (a run cut by the record's start or end is incomplete).
    A missing force sample inside a run does not end it."""
    fy = trial.force[:, 1]
    loaded = np.where(np.isfinite(fy), fy > settings.stance_threshold, np.nan)
    # Carry the last known state through missing samples (no data invented: only the
    # on/off decision is carried, the sample itself stays missing).
    state = np.zeros(len(fy), dtype=bool)
    last = False
    for i, value in enumerate(loaded):
        if not np.isnan(value):
            last = bool(value)
        state[i] = last
    edges = np.flatnonzero(np.diff(np.concatenate([[0], state.astype(int), [0]])))
    phases = []
    for start, stop in zip(edges[::2], edges[1::2]):
        if start == 0 or stop == len(fy) or stop - start < settings.min_stance_samples:
            continue
        phases.append(Stance(int(start), int(stop), float(trial.time[start]), float(trial.time[stop - 1])))
    if not phases:
        raise TrialError(trial.source, f"no complete stance phase: the vertical force never rises above "
                                       f"{settings.stance_threshold:g} N and falls back inside the record")
    return phases


SHANK_LENGTHS = (0.1, 1.0)
"""m: the knee-to-ankle marker distances of a human shank that a trial may give (an adult's
is 0.35-0.5 m); marker coordinates in millimetres or centimetres fall far outside."""


def check_shank(trial: Trial, knee: np.ndarray, ankle: np.ndarray, time: np.ndarray) -> None:
    """Refuse a stance whose knee and ankle markers define no shank: coinciding markers
    (no axis), or distances no shank has (coordinates not in metres)."""
    lengths = np.linalg.norm(knee - ankle, axis=1)
    if not len(lengths):
        return
    short = np.flatnonzero(lengths < 1e-6)
    if len(short):
        raise TrialError(trial.source, f"the knee and ankle markers coincide at {len(short)} stance sample(s) "
                                       f"(first at t = {time[short[0]]:g} s): the shank has no axis")
    low, high = SHANK_LENGTHS
    median = float(np.median(lengths))
    if not low <= median <= high:
        raise TrialError(trial.source, f"the knee marker is {median:.4g} m from the ankle marker (median over the "
                                       f"stance), outside {low:g}-{high:g} m for a shank: marker coordinates must "
                                       "be in metres")


FOOT_MARKERS = ("ankle", "heel", "toe")
"""The markers on the foot: the force plate's surface lies below each of them in stance."""


def check_plate(trial: Trial, rows: np.ndarray) -> None:
    """Refuse a force plate whose surface is not below the foot's markers in stance (the
    ankle, and the heel and toe markers where the trial has them, centimetres above the
    sole): a `plate_height` above them (centimetres given as metres, say) puts the centre
    of pressure inside the foot, a roll-over shape no foot has."""
    markers = {"ankle": trial.ankle, **{k: v for k, v in trial.markers.items() if k in FOOT_MARKERS}}
    for name in FOOT_MARKERS:
        if name not in markers:
            continue
        height = markers[name][rows, 1]
        above = np.flatnonzero(height <= trial.plate_height)
        if len(above):
            raise TrialError(trial.source, f"plate_height {trial.plate_height:g} m is not below the {name} marker "
                                           f"at {len(above)} stance sample(s) (first at t = "
                                           f"{trial.time[rows][above[0]]:g} s, the {name} at "
                                           f"{height[above[0]]:.4g} m): the force plate's surface lies below the "
                                           "foot, and plate_height is in metres")


def shank_frame(knee: np.ndarray, ankle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit axes (e_x, e_y) of the shank frame per sample: e_y from the ankle to the
    knee, e_x = e_y turned clockwise (forwards).  Eq 5.1 with e_y = (-sin t, cos t)."""
    axis = knee - ankle
    e_y = axis / np.linalg.norm(axis, axis=1)[:, None]
    e_x = np.column_stack([e_y[:, 1], -e_y[:, 0]])
    return e_x, e_y


@dataclass(frozen=True)
class RolloverData:
    """The roll-over shape of one stance phase and the forces at the same samples.

    Arrays over the stance's usable samples (all of x, y, force present)."""

    source: str
    stance: Stance
    time: np.ndarray
    stance_time: np.ndarray     # 0 at the stance's first sample, 1 at its last
    x: np.ndarray               # shank frame (m), forward
    y: np.ndarray               # shank frame (m), towards the knee
    force: np.ndarray           # (n, 2) horizontal, vertical (N), lab frame
    force_shank: np.ndarray     # (n, 2) the same force in the shank frame
    shank_angle: np.ndarray     # theta_ankle of eq 5.1 (rad), positive: knee behind the ankle
    cop_x: np.ndarray
    in_shape: np.ndarray        # bool: the samples that make the roll-over shape (TrialSettings)
    body_weight: float          # N
    missing: int                # samples of the stance left out for a missing value
    mirrored: bool = False
    """The subject walked towards -X in this stance (its centre of pressure ran backwards in
    the shank frame): the stance is read in its mirror image, x forwards as ever."""

    @property
    def shape_x(self) -> np.ndarray:
        return self.x[self.in_shape]

    @property
    def shape_y(self) -> np.ndarray:
        return self.y[self.in_shape]


def rollover_shape(trial: Trial, stance: Stance, mass: float,
                   settings: TrialSettings = TrialSettings()) -> RolloverData:
    """Eq 5.1: the centre of pressure of `stance` in the shank frame, with the ground
    reaction force at the same samples; `in_shape` marks the roll-over shape's samples
    (loaded by at least `min_load` body weights, up to `shape_end`)."""
    if not mass > 0:
        raise TrialError(trial.source, f"body mass {mass!r} kg: must be > 0")
    rows = np.arange(stance.start, stance.stop)
    knee, ankle, force = trial.knee[rows], trial.ankle[rows], trial.force[rows]
    usable = (np.all(np.isfinite(knee), axis=1) & np.all(np.isfinite(ankle), axis=1)
              & np.all(np.isfinite(force), axis=1) & np.isfinite(trial.cop_x[rows]))
    rows, knee, ankle, force = rows[usable], knee[usable], ankle[usable], force[usable]
    cop = np.column_stack([trial.cop_x[rows], np.full(len(rows), trial.plate_height)])
    check_shank(trial, knee, ankle, trial.time[rows])
    check_plate(trial, rows)
    time = trial.time[rows]
    stance_time = (time - stance.time_start) / stance.duration
    weight = mass * STANDARD_GRAVITY
    in_shape = force[:, 1] >= settings.min_load * weight
    if settings.shape_end is ShapeEnd.SECOND_FORCE_PEAK and np.any(stance_time >= 0.5):
        late = np.flatnonzero(stance_time >= 0.5)
        in_shape &= np.arange(len(rows)) <= late[np.argmax(force[late, 1])]
    e_x, e_y = shank_frame(knee, ankle)
    x = np.sum((cop - ankle) * e_x, axis=1)
    # The centre of pressure runs from heel to toe, forwards in the shank frame (whose x is
    # forwards for a walk towards +X; on a treadmill the lab's X of it runs backwards with
    # the belt): running backwards, the subject walks towards -X, and the stance is read in
    # its mirror image (X, the horizontal force).
    mirrored = np.count_nonzero(in_shape) > 1 and x[in_shape][-1] < x[in_shape][0]
    if mirrored:
        flip = np.array([-1.0, 1.0])
        knee, ankle, force, cop = knee * flip, ankle * flip, force * flip, cop * flip
        e_x, e_y = shank_frame(knee, ankle)
    d = cop - ankle
    x, y = np.sum(d * e_x, axis=1), np.sum(d * e_y, axis=1)
    check_centre_of_pressure(trial, x[in_shape], y[in_shape], time[in_shape])
    return RolloverData(
        trial.source, stance, time, stance_time, x=x, y=y, force=force,
        force_shank=np.column_stack([np.sum(force * e_x, axis=1), np.sum(force * e_y, axis=1)]),
        shank_angle=np.arctan2(-e_y[:, 0], e_y[:, 1]), cop_x=cop[:, 0], in_shape=in_shape,
        body_weight=weight, missing=int(np.count_nonzero(~usable)), mirrored=bool(mirrored))


MAX_COP_DISTANCE = 0.35
"""m: how far from the ankle marker a foot's centre of pressure can be (a foot is 0.2-0.3 m
long, the ankle over its back third)."""


def check_centre_of_pressure(trial: Trial, x: np.ndarray, y: np.ndarray, time: np.ndarray) -> None:
    """Refuse a roll-over shape whose centre of pressure lies where no foot is: further
    than `MAX_COP_DISTANCE` from the ankle marker (a moment in N mm, the force in kN, X and
    Y swapped)."""
    if not len(x):
        return
    distance = np.hypot(x, y)
    far = int(np.argmax(distance))
    if distance[far] > MAX_COP_DISTANCE:
        raise TrialError(trial.source, f"the centre of pressure is {distance[far]:.4g} m from the ankle marker at "
                                       f"t = {time[far]:g} s (a foot's is within {MAX_COP_DISTANCE:g} m of it): "
                                       "moment_z must be in N m, the forces in N and the coordinates in metres, "
                                       "X along the walkway and Y up, and plate_height the plate's surface in "
                                       "the markers' frame")


def trial_rollovers(trial: Trial, mass: float, settings: TrialSettings = TrialSettings()) -> list[RolloverData]:
    """The roll-over shape of every complete stance phase of the trial (body mass in kg)."""
    return [rollover_shape(trial, stance, mass, settings) for stance in stance_phases(trial, settings)]
