"""The pilot's quickened display as geometry: pure functions returning numpy arrays (no rerun).

The HUD is drawn in *view degrees* on a fixed canvas, x to the right and y down (the screen
convention of Rerun's 2D views): the boresight (where the nose points) is the origin and one
unit is one degree of elevation, so a flight-path marker sits ``gamma - theta`` degrees above
the boresight along the ladder's up axis, which leans with the bank. The horizon and pitch
ladder come from the latest attitude; the two flight-path markers are the *delayed* one
(gamma as received) and the *quickened* one (gamma predicted across the horizon).

The 3D view is in metres, east-north-up (x east, y north, z up), from LOCAL_POSITION_NED.

A segment array has shape (n, 2, 2) (n two-point strips); a strip is (k, 2); a label list is
(positions (n, 2), texts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# the canvas (view degrees): the pitch area in the middle, tapes and the g meter beside it
CANVAS_X = (-34.0, 34.0)
CANVAS_Y = (-21.0, 21.0)
PITCH_WINDOW = 15.0  # |x|, |y| of the area the horizon and ladder are clipped to
LADDER_STEP_DEG = 5.0
LADDER_GAP = 2.5  # half the gap in a rung, where the markers fly
LADDER_HALF_LENGTH = 8.0
SPEED_TAPE_X = -21.0
ALT_TAPE_X = 21.0
G_METER_X = -30.0
TAPE_HALF_HEIGHT = 14.0

GREEN, AMBER, RED = (80, 220, 100), (255, 190, 0), (255, 60, 60)
# the link badge's thresholds (README, "The link badge"): loss as a fraction of the requested
# samples missing over the loss window (rps_gcs.session.link), silence and lateness as fractions
# of the failsafe timeout
LOSS_AMBER = 0.20  # a fifth of the samples missing: not green
LOSS_RED = 0.50  # half of them missing: red (the picture is mostly holes)
SILENCE_AMBER = 0.25  # no sample for a quarter of the failsafe timeout: amber (red at the timeout)
LATE_AMBER = 0.25  # the newest sample older than the expected downlink by a quarter of the timeout: amber
# the link estimate's states (the station's snapshot: LinkEstimate.valid and suspect)
LINK_TRUSTED = "trusted"  # measured (TIMESYNC and sample ages) and consistent
LINK_CONVERGING = "converging"  # not measured yet: the configured delays stand
LINK_SUSPECT = "suspect"  # measured, but it does not add up: the configured delays stand


def rotation2(roll_rad: float) -> np.ndarray:
    """The ladder's axes on screen: column 0 along the horizon (to the right), column 1 'up'
    in elevation. Screen y points down, so 'up' is -y; a right bank (roll > 0) lifts the
    horizon's right-hand end (it rotates counter-clockwise as the pilot sees it)."""
    c, s = math.cos(roll_rad), math.sin(roll_rad)
    return np.array([[c, -s], [-s, -c]])


def elevation_point(elevation_deg: float, pitch_rad: float, roll_rad: float, along: float = 0.0) -> np.ndarray:
    """Where a direction ``elevation_deg`` above the horizon (and ``along`` units along it) is
    drawn, for the vehicle's pitch and roll."""
    axes = rotation2(roll_rad)
    return axes @ np.array([along, elevation_deg - math.degrees(pitch_rad)])


def clip_segments(p0: np.ndarray, p1: np.ndarray, half: float = PITCH_WINDOW) -> np.ndarray:
    """The parts of segments p0[i]-p1[i] (each (n, 2)) inside the square |x|, |y| <= half
    (Liang-Barsky, vectorised); segments wholly outside are dropped: (m, 2, 2)."""
    out, keep = _clip(p0, p1, half)
    return out[keep]


def _clip(p0: np.ndarray, p1: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    p0, p1 = np.atleast_2d(p0).astype(float), np.atleast_2d(p1).astype(float)
    d = p1 - p0
    t0, t1 = np.zeros(len(p0)), np.ones(len(p0))
    keep = np.ones(len(p0), dtype=bool)
    for p, q in ((-d[:, 0], p0[:, 0] + half), (d[:, 0], half - p0[:, 0]), (-d[:, 1], p0[:, 1] + half),
                 (d[:, 1], half - p0[:, 1])):
        parallel = p == 0.0
        keep &= ~(parallel & (q < 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(parallel, 0.0, q / np.where(parallel, 1.0, p))
        t0 = np.where(~parallel & (p < 0.0), np.maximum(t0, r), t0)
        t1 = np.where(~parallel & (p > 0.0), np.minimum(t1, r), t1)
    keep &= t0 <= t1
    return np.stack([p0 + t0[:, None] * d, p0 + t1[:, None] * d], axis=1), keep


def clip_segment(p0: np.ndarray, p1: np.ndarray, half: float = PITCH_WINDOW) -> np.ndarray | None:
    """One segment clipped to the pitch window ((2, 2)), or None when it is out of view."""
    out = clip_segments(p0, p1, half)
    return out[0] if len(out) else None


def horizon(pitch_rad: float, roll_rad: float, half_length: float = 40.0) -> np.ndarray:
    """The horizon line, clipped to the pitch window: (0, 2, 2) when it is out of view."""
    return clip_segments(elevation_point(0.0, pitch_rad, roll_rad, -half_length),
                         elevation_point(0.0, pitch_rad, roll_rad, half_length))


def _rungs_in_view(pitch_rad: float, step_deg: float, span_deg: float) -> np.ndarray:
    """Rung elevations (not 0) that can appear in the window at this pitch, whatever the roll."""
    reach = PITCH_WINDOW * math.sqrt(2.0) + LADDER_HALF_LENGTH
    pd = math.degrees(pitch_rad)
    n = int(span_deg // step_deg)
    k = np.arange(math.ceil((pd - reach) / step_deg), math.floor((pd + reach) / step_deg) + 1)
    k = k[(k != 0) & (np.abs(k) <= n)]
    return k * step_deg


def pitch_ladder(pitch_rad: float, roll_rad: float, step_deg: float = LADDER_STEP_DEG,
                 span_deg: float = 90.0) -> tuple[np.ndarray, np.ndarray]:
    """Rungs every ``step_deg`` (not 0: that is the horizon) as segments clipped to the window,
    each rung split around the centre; negative rungs are dashed (two pieces a side). Returns
    (segments (n, 2, 2), the elevation of each segment)."""
    e = _rungs_in_view(pitch_rad, step_deg, span_deg)
    solid = [(LADDER_GAP, LADDER_HALF_LENGTH)]
    dashed = [(LADDER_GAP, LADDER_GAP + 2.2), (LADDER_GAP + 3.2, LADDER_HALF_LENGTH)]
    a, b, el = [], [], []
    for pieces, sel in ((solid, e[e > 0]), (dashed, e[e < 0])):
        for side in (-1.0, 1.0):
            for lo, hi in pieces:
                a.append(np.column_stack([np.full(len(sel), side * lo), sel]))
                b.append(np.column_stack([np.full(len(sel), side * hi), sel]))
                el.append(sel)
    if not el or not sum(len(x) for x in el):
        return np.zeros((0, 2, 2)), np.zeros(0)
    a, b, el = np.vstack(a), np.vstack(b), np.concatenate(el)
    axes = rotation2(roll_rad)
    shift = np.array([0.0, math.degrees(pitch_rad)])
    p0, p1 = (a - shift) @ axes.T, (b - shift) @ axes.T
    segs, keep = _clip(p0, p1, PITCH_WINDOW)
    return segs[keep], el[keep]


def ladder_labels(pitch_rad: float, roll_rad: float, step_deg: float = 2 * LADDER_STEP_DEG,
                  span_deg: float = 90.0) -> tuple[np.ndarray, list[str]]:
    """Numbers at the right-hand end of every other rung that is in view."""
    e = _rungs_in_view(pitch_rad, step_deg, span_deg)
    if not len(e):
        return np.zeros((0, 2)), []
    axes = rotation2(roll_rad)
    p = (np.column_stack([np.full(len(e), LADDER_HALF_LENGTH + 1.8), e - math.degrees(pitch_rad)])) @ axes.T
    ok = np.all(np.abs(p) <= PITCH_WINDOW + 2.0, axis=1)
    return p[ok], [f"{v:+.0f}" for v in e[ok]]


def circle(center: np.ndarray, radius: float, n: int = 16) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return center + radius * np.column_stack([np.cos(a), np.sin(a)])


def delayed_marker(center: np.ndarray, roll_rad: float, size: float = 0.6) -> list[np.ndarray]:
    """The classic flight-path marker (circle, wings, fin) for gamma as received."""
    ax = rotation2(roll_rad)
    right, up = ax[:, 0], ax[:, 1]
    return [circle(center, size),
            np.array([center - right * size, center - right * 2.6 * size]),
            np.array([center + right * size, center + right * 2.6 * size]),
            np.array([center + up * size, center + up * 1.9 * size])]


def quickened_marker(center: np.ndarray, roll_rad: float, size: float = 0.8) -> list[np.ndarray]:
    """The quickened flight-path marker: a diamond with a centre cross, visibly unlike the
    delayed one (and drawn thicker, in another colour)."""
    ax = rotation2(roll_rad)
    right, up = ax[:, 0], ax[:, 1]
    diamond = np.array([center + up * size, center + right * size, center - up * size, center - right * size,
                        center + up * size])
    return [diamond, np.array([center - right * 0.4 * size, center + right * 0.4 * size]),
            np.array([center - up * 0.4 * size, center + up * 0.4 * size])]


def command_caret(center: np.ndarray, roll_rad: float, size: float = 0.9) -> np.ndarray:
    """A caret pointing at the commanded flight-path angle from the left of the ladder."""
    ax = rotation2(roll_rad)
    right, up = ax[:, 0], ax[:, 1]
    tip = center - right * (LADDER_GAP + 0.2)
    return np.array([tip - right * 1.5 * size + up * size, tip, tip - right * 1.5 * size - up * size])


def tape(value: float, x: float, spacing: float, major_every: int, units_per_step: float = 2.0,
         half_height: float = TAPE_HALF_HEIGHT, side: float = 1.0) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """A moving vertical tape centred on ``value``: its spine and ticks as segments, and the
    labels of the major ticks (positions, texts). ``spacing`` is the value between ticks,
    drawn ``units_per_step`` apart; ``side`` +1 puts ticks to the right of the spine."""
    segs = [np.array([[x, -half_height], [x, half_height]])]
    pos, txt = [], []
    steps_visible = int(half_height / units_per_step)
    base = math.floor(value / spacing)
    for k in range(base - steps_visible - 1, base + steps_visible + 2):
        v = k * spacing
        y = -(v - value) / spacing * units_per_step  # screen y down: larger values higher
        if abs(y) > half_height:
            continue
        major = k % major_every == 0
        length = 1.4 if major else 0.7
        segs.append(np.array([[x, y], [x + side * length, y]]))
        if major and abs(y) > 1.6:  # the value box covers the middle
            pos.append([x + side * 3.2, y])
            txt.append(f"{v:.0f}")
    return np.array(segs), (np.array(pos) if pos else np.zeros((0, 2))), txt


def value_box(x: float, value_text_width: float = 5.0, side: float = 1.0) -> np.ndarray:
    """The box around a tape's current value (a closed strip)."""
    x0, x1 = x + side * 0.2, x + side * (0.2 + value_text_width)
    return np.array([[x0, -1.3], [x1, -1.3], [x1, 1.3], [x0, 1.3], [x0, -1.3]])


def g_meter_y(n_g: float, n_min_g: float = -2.0, n_max_g: float = 6.0,
              half_height: float = TAPE_HALF_HEIGHT) -> float:
    """Screen y of a load factor on the g meter's fixed scale (clamped to its ends)."""
    f = (min(max(n_g, n_min_g), n_max_g) - n_min_g) / (n_max_g - n_min_g)
    return half_height - 2.0 * half_height * f


def g_meter(n_min_g: float = -2.0, n_max_g: float = 6.0, x: float = G_METER_X) -> tuple[np.ndarray, np.ndarray,
                                                                                         list[str]]:
    """The g meter's fixed scale: spine, a tick per g (long at 0 and 1 g), labels."""
    segs = [np.array([[x, g_meter_y(n_min_g, n_min_g, n_max_g)], [x, g_meter_y(n_max_g, n_min_g, n_max_g)]])]
    pos, txt = [], []
    for n in range(math.ceil(n_min_g), math.floor(n_max_g) + 1):
        y = g_meter_y(n, n_min_g, n_max_g)
        segs.append(np.array([[x, y], [x + (1.6 if n in (0, 1) else 0.8), y]]))
        pos.append([x - 2.6, y])
        txt.append(f"{n:d}")
    return np.array(segs), np.array(pos), txt


def g_pointer(n_g: float, x: float = G_METER_X, side: float = 1.0, n_min_g: float = -2.0,
              n_max_g: float = 6.0) -> np.ndarray:
    """A triangle pointing at ``n_g`` on the g meter (closed strip); side +1: right of it."""
    y = g_meter_y(n_g, n_min_g, n_max_g)
    x0 = x + side * 0.3
    return np.array([[x0, y], [x0 + side * 1.6, y - 0.8], [x0 + side * 1.6, y + 0.8], [x0, y]])


@dataclass(frozen=True)
class Badge:
    text: str
    level: str  # "ok", "stale" or "lost"
    color: tuple[int, int, int]


def link_badge(f: HudFrame) -> Badge:
    """The link badge of frame ``f`` (pure): the measured RTT, the horizon flown, the loss and the
    newest sample's age, coloured by link_level. ``f.loss`` None (its window not full yet) and an
    RTT not measured yet are shown as "—", never as a number."""
    rtt = "—" if f.rtt_s is None or not math.isfinite(f.rtt_s) else f"{f.rtt_s:.2f} s"
    lost = "—" if f.loss is None or not math.isfinite(f.loss) else f"{100.0 * f.loss:.0f} %"
    text = f"RTT {rtt}  horizon {f.horizon_s:.2f} s  loss {lost}  age {f.age_s:.2f} s"
    if f.link_state != LINK_TRUSTED:
        text += f"  link {f.link_state}"
    level = link_level(f)
    return Badge(text, level, {"ok": GREEN, "stale": AMBER, "lost": RED}[level])


def link_level(f: HudFrame) -> str:
    """How far the pilot's picture can be trusted: "lost" (red) in failsafe, after the failsafe
    timeout of silence, with LOSS_RED of the samples missing, or when the newest sample is older
    than the station flies (``age_bound_s``: it treats it as loss); "stale" (amber) with any alert,
    while the link estimate is not trusted (not converged, or suspect), with LOSS_AMBER missing,
    after SILENCE_AMBER of the timeout without a sample, or when the newest sample is LATE_AMBER of
    the timeout older than the expected downlink; "ok" (green) otherwise. A loss not judged yet
    (None) counts for nothing either way."""
    timeout, age, loss = f.failsafe_timeout_s, f.age_s, f.loss
    judged = loss is not None and math.isfinite(loss)
    bound = f.age_bound_s if f.age_bound_s is not None else math.inf
    if (f.failsafe or f.silence_s is None or not f.silence_s <= timeout or (judged and loss >= LOSS_RED)
            or not age <= bound):
        return "lost"
    expected_age = f.downlink_s if f.downlink_s is not None and math.isfinite(f.downlink_s) else 0.0
    if (f.alerts or f.link_state != LINK_TRUSTED or (judged and loss >= LOSS_AMBER)
            or f.silence_s > SILENCE_AMBER * timeout or age > expected_age + LATE_AMBER * timeout):
        return "stale"
    return "ok"


def banner(engaged: bool, failsafe: bool) -> tuple[str, tuple[int, int, int]] | None:
    """The mode banner: FAILSAFE (red) over NOT ENGAGED (amber); nothing while flying."""
    if failsafe:
        return "FAILSAFE", RED
    if not engaged:
        return "NOT ENGAGED", AMBER
    return None


# ---- the 3D view ----------------------------------------------------------------------------

def ned_to_enu(p_ned: tuple[float, float, float]) -> np.ndarray:
    return np.array([p_ned[1], p_ned[0], -p_ned[2]], dtype=float)


def integrate_path(p0_enu: np.ndarray, speed_mps: float, heading_rad: float, gammas_rad: np.ndarray,
                   dt_s: float) -> np.ndarray:
    """Positions flown from ``p0_enu`` at constant speed and heading (from north, to the east)
    with the flight-path angles ``gammas_rad`` held for ``dt_s`` each: (len + 1, 3)."""
    g = np.asarray(gammas_rad, dtype=float)
    step = speed_mps * dt_s * np.column_stack([np.cos(g) * math.sin(heading_rad), np.cos(g) * math.cos(heading_rad),
                                               np.sin(g)])
    return p0_enu + np.vstack([np.zeros(3), np.cumsum(step, axis=0)])


def predicted_path(p_delayed_enu: np.ndarray, speed_mps: float, heading_rad: float, gamma_delayed_rad: float,
                   gamma_pred_rad: float, horizon_s: float, n: int = 20) -> np.ndarray:
    """The path over the prediction horizon from the delayed position: gamma taken linearly
    from the delayed to the predicted value (the predictor gives only the end point)."""
    if horizon_s <= 0.0:
        return np.array([p_delayed_enu, p_delayed_enu])
    f = (np.arange(n) + 0.5) / n
    return integrate_path(p_delayed_enu, speed_mps, heading_rad,
                          gamma_delayed_rad + f * (gamma_pred_rad - gamma_delayed_rad), horizon_s / n)


def point_along(path: np.ndarray, fraction: float) -> np.ndarray:
    """The point a ``fraction`` of the way along a path's samples (linear in index)."""
    x = min(max(fraction, 0.0), 1.0) * (len(path) - 1)
    i = min(int(x), len(path) - 2)
    return path[i] + (x - i) * (path[i + 1] - path[i])


def aircraft_outline(length_m: float = 250.0) -> list[np.ndarray]:
    """A wire aircraft in body axes (x forward, y left, z up), nose at +x: fuselage, wing,
    tailplane and fin, as strips (drawn ~10x life size: the view spans kilometres)."""
    L = length_m
    return [np.array([[0.5 * L, 0, 0], [-0.5 * L, 0, 0]]),
            np.array([[0.1 * L, 0, 0], [-0.1 * L, 0.55 * L, 0], [-0.2 * L, 0.55 * L, 0], [-0.1 * L, 0, 0],
                      [-0.2 * L, -0.55 * L, 0], [-0.1 * L, -0.55 * L, 0], [0.1 * L, 0, 0]]),
            np.array([[-0.38 * L, 0, 0], [-0.5 * L, 0.2 * L, 0], [-0.5 * L, -0.2 * L, 0], [-0.38 * L, 0, 0]]),
            np.array([[-0.36 * L, 0, 0], [-0.5 * L, 0, 0.18 * L], [-0.5 * L, 0, 0]])]


def body_to_enu_quaternion(heading_rad: float, pitch_rad: float, roll_rad: float) -> np.ndarray:
    """The rotation from body axes (x forward, y left, z up) to east-north-up for a heading
    (from north, clockwise), pitch (nose up positive) and roll (right wing down positive),
    as a quaternion (x, y, z, w)."""
    def q_axis(axis, angle):
        h = 0.5 * angle
        return np.array([*(np.asarray(axis, float) * math.sin(h)), math.cos(h)])

    def mul(a, b):
        ax, ay, az, aw = a
        bx, by, bz, bw = b
        return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                         aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])

    # body x starts along east: yaw about up to the heading (east is heading pi/2); a positive
    # turn about the left axis puts the nose down, so the nose comes up by -pitch; a positive
    # turn about the nose lifts the left wing (right wing down)
    yaw = q_axis((0, 0, 1), math.pi / 2.0 - heading_rad)
    pitch = q_axis((0, 1, 0), -pitch_rad)
    roll = q_axis((1, 0, 0), roll_rad)
    return mul(mul(yaw, pitch), roll)


def rotate(q_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors (n, 3) by a unit quaternion (x, y, z, w)."""
    x, y, z, w = q_xyzw
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return np.asarray(v) @ R.T


# ---- one frame: what the station knows -> what is drawn ---------------------------------------

WHITE, GREY = (235, 235, 235), (150, 150, 150)
DELAYED_COLOR, QUICKENED_COLOR, COMMAND_COLOR = (255, 140, 0), (0, 200, 255), (230, 90, 200)
N_Y_COLOR, N_YC_COLOR = (0, 200, 255), (255, 80, 80)


@dataclass(frozen=True)
class HudFrame:
    """What the HUD and the 3D view show at one instant (station time). Angles in rad, the
    load factors total (1 g level). ``None``: not known (yet) — drawn without that element."""

    t_s: float
    gamma_delayed_rad: float
    pitch_rad: float | None = None  # ATTITUDE; None: the pitch ladder follows gamma
    roll_rad: float = 0.0
    gamma_pred_rad: float | None = None
    gamma_cmd_rad: float | None = None
    n_y_g: float | None = None
    n_yc_g: float | None = None
    airspeed_mps: float | None = None
    altitude_m: float | None = None
    rtt_s: float | None = None
    horizon_s: float = 0.0
    loss: float | None = 0.0  # None: its window is not full yet (no figure shown)
    age_s: float = 0.0  # the newest sample's age
    silence_s: float | None = None  # since the last sample arrived; None: none has
    failsafe_timeout_s: float = 0.5
    age_bound_s: float | None = None  # the oldest sample the station flies; None: no bound (a simulation)
    downlink_s: float | None = None  # the age a sample is expected to have (the link estimate's downlink)
    link_state: str = LINK_CONVERGING  # LINK_TRUSTED, LINK_CONVERGING or LINK_SUSPECT
    engaged: bool = False
    failsafe: bool = False
    # the 3D view (ENU metres); None: no position telemetry
    position_enu_m: tuple[float, float, float] | None = None
    heading_rad: float = 0.0
    speed_mps: float | None = None
    # plain-word conditions the pilot must see ("station overloaded", "link suspect", "stale
    # telemetry", "display lagging"): drawn large, and the link badge is never green with any
    alerts: tuple[str, ...] = ()
    # the wall-clock time [s since the epoch] the frame was handed to the viewer (live only):
    # drawn as a clock and as a machine-readable timecode, so the picture's age can be read off
    # the screen (bench/hud_lag.py); None (a lockstep simulation's frames): neither is drawn
    wall_s: float | None = None


def as_segments(strips: list[np.ndarray]) -> np.ndarray:
    """Strips (each (k, 2)) -> two-point segments (n, 2, 2): one array the viewer takes in a
    single conversion (a list of small strips costs a conversion each to log: docs/performance.md)."""
    segs = [np.stack([s[:-1], s[1:]], axis=1) for s in (np.asarray(x, dtype=float) for x in strips) if len(s) >= 2]
    return np.concatenate(segs) if segs else np.zeros((0, 2, 2))


# every moving HUD entity has one colour, a line radius and a draw order: logged once as
# static data, so that a frame carries only the geometry (what the recording's size is made of)
HUD_STYLES: dict[str, tuple[tuple[int, int, int], float, float]] = {
    "horizon": (WHITE, 0.14, 4.0),
    "ladder": (GREEN, 0.1, 4.0),
    "tapes": (WHITE, 0.1, 4.0),
    "g/n_y": (N_Y_COLOR, 0.15, 6.0),
    "g/n_yc": (N_YC_COLOR, 0.15, 6.0),
    "command": (COMMAND_COLOR, 0.2, 8.0),
    "fpm/delayed": (DELAYED_COLOR, 0.16, 10.0),
    "fpm/quickened": (QUICKENED_COLOR, 0.28, 11.0),
}


@dataclass(frozen=True)
class HudScene:
    strips: dict[str, np.ndarray]  # entity (under /hud, one of HUD_STYLES) -> segments (n, 2, 2)
    label_positions: np.ndarray  # (n, 2): ladder numbers, tape numbers and values, the g readout
    label_texts: list[str]
    badge: Badge
    banner: tuple[str, tuple[int, int, int]] | None
    alerts: list[str]  # upper case, one label each (hud/alerts), red
    quickened_center: np.ndarray | None
    delayed_center: np.ndarray


def _finite(v: float | None) -> bool:
    return v is not None and math.isfinite(v)


def hud_scene(f: HudFrame) -> HudScene:
    """Everything the HUD draws for one frame, as segments and labels in screen view-degrees.
    An element whose value is unknown is drawn empty (its entity gets no segments)."""
    pitch = f.pitch_rad if _finite(f.pitch_rad) else f.gamma_delayed_rad
    roll = f.roll_rad if _finite(f.roll_rad) else 0.0
    strips: dict[str, list[np.ndarray]] = {name: [] for name in HUD_STYLES}
    lab_p: list = []
    lab_t: list[str] = []

    strips["horizon"] = list(horizon(pitch, roll))
    strips["ladder"] = list(pitch_ladder(pitch, roll)[0])
    p, t = ladder_labels(pitch, roll)
    lab_p += list(p)
    lab_t += t

    def marker_at(gamma):
        return np.clip(elevation_point(math.degrees(gamma), pitch, roll), -PITCH_WINDOW + 1.5, PITCH_WINDOW - 1.5)

    d_c = marker_at(f.gamma_delayed_rad)
    strips["fpm/delayed"] = delayed_marker(d_c, roll)
    q_c = None
    if _finite(f.gamma_pred_rad):
        q_c = marker_at(f.gamma_pred_rad)
        strips["fpm/quickened"] = quickened_marker(q_c, roll)
    if _finite(f.gamma_cmd_rad):
        strips["command"] = [command_caret(marker_at(f.gamma_cmd_rad), roll)]

    for value, x, spacing, side, unit in ((f.airspeed_mps, SPEED_TAPE_X, 5.0, -1.0, "m/s"),
                                          (f.altitude_m, ALT_TAPE_X, 50.0, 1.0, "m")):
        if not _finite(value):
            continue
        segs, p, t = tape(value, x, spacing, 2, side=side)
        strips["tapes"] += list(segs) + [value_box(x + side * 1.6, 5.6, side)]
        lab_p += list(p) + [[x + side * 4.4, 0.0]]
        lab_t += t + [f"{value:.0f} {unit}"]
    if _finite(f.n_y_g):
        strips["g/n_y"] = [g_pointer(f.n_y_g, side=1.0)]
        lab_p.append([G_METER_X + 2.0, TAPE_HALF_HEIGHT + 2.0])
        lab_t.append(f"n {f.n_y_g:.2f} g" + (f" / cmd {f.n_yc_g:.2f}" if _finite(f.n_yc_g) else ""))
    if _finite(f.n_yc_g):
        strips["g/n_yc"] = [g_pointer(f.n_yc_g, side=-1.0)]

    if f.wall_s is not None:  # the frame's clock beside its timecode: how old the picture is
        lab_p.append([TIMECODE_X[0] - 6.0, TIMECODE_Y])
        lab_t.append(frame_clock(f.wall_s))
    badge = link_badge(f)
    return HudScene({k: as_segments(v) for k, v in strips.items()},
                    np.array(lab_p) if lab_p else np.zeros((0, 2)), lab_t, badge, banner(f.engaged, f.failsafe),
                    [a.upper() for a in f.alerts], q_c, d_c)


# ---- alerts and the frame's own clock ----------------------------------------------------------

ALERT_X, ALERT_Y0, ALERT_DY = 0.0, -12.5, 1.8  # stacked down from above the boresight, in the pitch window


def alert_positions(n: int) -> np.ndarray:
    """Where ``n`` alert labels are drawn: (n, 2), one under the other."""
    return np.column_stack([np.full(n, ALERT_X), ALERT_Y0 + ALERT_DY * np.arange(n)]) if n else np.zeros((0, 2))


def frame_clock(wall_s: float) -> str:
    """The frame's wall-clock time as the pilot reads it against a clock: 'made 14:35:21.4 UTC'."""
    t = math.floor(wall_s * 10.0) / 10.0
    h, m, sec = int(t // 3600) % 24, int(t // 60) % 60, t % 60.0
    return f"made {h:02d}:{m:02d}:{sec:04.1f} UTC"


# A machine-readable copy of the frame's wall clock along the bottom edge: two magenta end
# dots and TIMECODE_BITS + TIMECODE_CHECK_BITS dots between them, lit for a 1, dark for a 0 (the
# milliseconds mod 2**24, 4.66 h before it wraps, then that value mod 15: every one-dot misread
# changes it by a power of two, which 15 never divides). bench/hud_lag.py reads it off a
# browser's screenshot and compares it with the wall clock: the lag of the picture itself.
TIMECODE_BITS, TIMECODE_CHECK_BITS = 24, 4
TIMECODE_X, TIMECODE_Y = (-20.0, 20.0), 19.7
TIMECODE_RADIUS = 0.55
TIMECODE_END, TIMECODE_ONE, TIMECODE_ZERO = (200, 0, 200), (170, 170, 170), (26, 30, 36)


def timecode_value(wall_s: float) -> int:
    return int(math.floor(wall_s * 1000.0)) % (1 << TIMECODE_BITS)


def timecode_bits(value: int) -> list[int]:
    """The dots between the end markers, most significant first: the value, then its check."""
    n = TIMECODE_BITS + TIMECODE_CHECK_BITS
    word = (value << TIMECODE_CHECK_BITS) | (value % 15)
    return [(word >> (n - 1 - i)) & 1 for i in range(n)]


def timecode_from_bits(bits: list[int]) -> int | None:
    """The value of ``timecode_bits``' output, or None when its check fails."""
    word = 0
    for b in bits:
        word = (word << 1) | int(b)
    value, check = word >> TIMECODE_CHECK_BITS, word & ((1 << TIMECODE_CHECK_BITS) - 1)
    return value if len(bits) == TIMECODE_BITS + TIMECODE_CHECK_BITS and value % 15 == check else None


def timecode_positions() -> np.ndarray:
    """Every dot's place, the end markers first and last: (bits + 2, 2)."""
    n = TIMECODE_BITS + TIMECODE_CHECK_BITS + 2
    return np.column_stack([np.linspace(TIMECODE_X[0], TIMECODE_X[1], n), np.full(n, TIMECODE_Y)])


def timecode_colors(wall_s: float) -> np.ndarray:
    """Every dot's colour for a frame handed over at ``wall_s``: (bits + 2, 3) uint8."""
    dots = [TIMECODE_ONE if b else TIMECODE_ZERO for b in timecode_bits(timecode_value(wall_s))]
    return np.array([TIMECODE_END, *dots, TIMECODE_END], dtype=np.uint8)


def hud_static() -> tuple[list[np.ndarray], list[tuple[int, int, int]], np.ndarray, list[str]]:
    """What never moves: the canvas border, the pitch window, the boresight (a 'W') and the g
    meter's scale; returns (strips, colours, label positions, label texts)."""
    x0, x1 = CANVAS_X
    y0, y1 = CANVAS_Y
    w = PITCH_WINDOW
    strips = [np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]),
              np.array([[-w, -w], [w, -w], [w, w], [-w, w], [-w, -w]]),
              np.array([[-3.0, 0.0], [-1.5, 0.0], [-0.75, 0.9], [0.0, 0.0], [0.75, 0.9], [1.5, 0.0], [3.0, 0.0]])]
    g_segs, g_pos, g_txt = g_meter()
    colors = [GREY, (70, 70, 70), WHITE] + [WHITE] * len(g_segs)
    return strips + list(g_segs), colors, g_pos, g_txt


@dataclass(frozen=True)
class WorldScene:
    predicted_path: np.ndarray  # (n, 3) over the horizon, from the delayed position
    predicted_now: np.ndarray  # (3,)
    predicted_pose: tuple[np.ndarray, np.ndarray]  # (translation, quaternion xyzw) at the horizon
    delayed_pose: tuple[np.ndarray, np.ndarray]
    reference_path: np.ndarray  # (n, 3) ahead of the predicted position


def world_scene(f: HudFrame, reference_ahead_s: float = 6.0) -> WorldScene | None:
    """The 3D view's moving parts, or None without position telemetry: the path over the
    horizon, the predicted position now (``age_s`` along it) and at the horizon, the vehicle
    at the predicted pose (pitch moved by the predicted change of gamma, alpha held) and a
    ghost at the delayed pose, and the reference path (the commanded gamma held) ahead."""
    if f.position_enu_m is None or not _finite(f.speed_mps):
        return None
    p0 = np.asarray(f.position_enu_m, dtype=float)
    pitch = f.pitch_rad if _finite(f.pitch_rad) else f.gamma_delayed_rad
    roll = f.roll_rad if _finite(f.roll_rad) else 0.0
    g_pred = f.gamma_pred_rad if _finite(f.gamma_pred_rad) else f.gamma_delayed_rad
    h = max(f.horizon_s, 0.0)
    path = predicted_path(p0, f.speed_mps, f.heading_rad, f.gamma_delayed_rad, g_pred, h)
    now = point_along(path, f.age_s / h) if h > 0 else p0
    q_pred = body_to_enu_quaternion(f.heading_rad, pitch + g_pred - f.gamma_delayed_rad, roll)
    q_del = body_to_enu_quaternion(f.heading_rad, pitch, roll)
    g_ref = f.gamma_cmd_rad if _finite(f.gamma_cmd_rad) else g_pred
    n = 20
    ref = integrate_path(path[-1], f.speed_mps, f.heading_rad, np.full(n, g_ref), reference_ahead_s / n)
    return WorldScene(path, now, (path[-1], q_pred), (p0, q_del), ref)


class Track:
    """The received track for the 3D view, bounded: a point every ``every_s`` (of station
    time), the last ``keep`` of them (default: 2 minutes at 1 Hz)."""

    def __init__(self, every_s: float = 1.0, keep: int = 120):
        self.every_s, self.keep = every_s, keep
        self._p: list[tuple[float, float, float]] = []
        self._t_last: float | None = None

    def add(self, t_s: float, p_enu) -> bool:
        """Take ``p_enu`` if a point is due; True when the track changed."""
        if p_enu is None or (self._t_last is not None and t_s - self._t_last < self.every_s):
            return False
        self._t_last = t_s
        self._p.append(tuple(p_enu))
        del self._p[:-self.keep]
        return True

    def points(self) -> np.ndarray:
        return np.array(self._p, dtype=float)
