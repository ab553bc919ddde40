"""Rerun logging: traces as time series, a MuJoCo model as a kinematic 3D replay, a layout.

Every function takes an explicit :class:`rerun.RecordingStream`; nothing here touches Rerun's
global recording, so several runs can be logged side by side from one process. Everything
lives on one timeline, ``"sim_time"`` (a duration in simulated seconds), so the 3D scene and
the plots scrub together.

Entity layout (``root`` arguments change the first part)::

    traces/<group>/<channel>      Scalars over sim_time, SeriesLines "<channel> [<unit>]"
    traces/other/<channel>        channels in no group
    world/<body>                  Transform3D of the body frame in the world, per sample
    world/<body>/<geom>           Capsules3D / Boxes3D / Ellipsoids3D / Cylinders3D, static
    world/lines/<name>            LineStrips3D between two sites, per sample

Written for rerun-sdk 0.41: ``rr.Scalars`` and ``rr.SeriesLines`` (``rr.Scalar``,
``set_time_seconds`` and ``rerun.dataframe`` are gone), whole columns with
``send_columns``, quaternions in xyzw order (MuJoCo stores wxyz).

The recording itself (:func:`open_recording`, :func:`replay`, :func:`read_recording`,
:func:`viewer_problem`) is :mod:`experiments.framework.recording`'s: import it from there.

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> import numpy as np
>>> from experiments.framework.recording import open_recording, read_recording
>>> from experiments.framework.trace import Trace
>>> t = np.linspace(0.0, 1.0, 101)
>>> trace = Trace(t, {"elbow_angle": np.sin(t)}, {"elbow_angle": "rad"})
>>> path = Path(tempfile.mkdtemp()) / "run.rrd"
>>> rec = open_recording(path, recording_name="example")
>>> log_trace(rec, trace, groups={"angle": ["elbow_angle"]})
>>> rec.send_blueprint(blueprint(["angle"], scene_root=None))
>>> rec.disconnect()
>>> read_recording(path)["traces/angle/elbow_angle"]
101
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from experiments.framework.trace import Trace

__all__ = ["TIMELINE", "log_trace", "log_mujoco_scene", "decimate", "activation_color", "blueprint"]

#: The timeline every logger here writes to (simulated time, a duration in seconds).
TIMELINE = "sim_time"

# Tableau 10: distinguishable series colours within one plot.
_PALETTE = np.array([
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
], dtype=np.uint8)

_LINE_RADIUS_M = 0.003
_LINE_DEFAULT_RGB = (200, 200, 200)
# MuJoCo's default geom rgba: a geom with a material and this rgba takes the material's.
_MJ_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0])


def _part(name: str) -> str:
    """One entity path part, escaped so a ``/`` or space in a name cannot split it."""
    return rr.escape_entity_path_part(str(name))


def _path(*parts: str) -> str:
    return "/".join(p.strip("/") for p in parts if p)


# --- traces ---------------------------------------------------------------------------------


def _series_name(channel: str, unit: str) -> str:
    label = channel.replace("_", " ")
    return f"{label} [{unit}]" if unit else label


def _grouped(trace: Trace, groups: Mapping[str, Iterable[str]] | None) -> dict[str, list[str]]:
    """Group name -> channel names, every channel of ``trace`` exactly once."""
    out: dict[str, list[str]] = {}
    owner: dict[str, str] = {}
    for group, names in (groups or {}).items():
        if isinstance(names, str):
            names = [names]
        for name in names:
            if name not in trace:
                raise ValueError(f"group {group!r} names channel {name!r}, which the trace "
                                 f"does not have; channels: {sorted(trace.names)}")
            if name in owner:
                raise ValueError(f"channel {name!r} is in groups {owner[name]!r} and "
                                 f"{group!r}; put it in one")
            owner[name] = group
            out.setdefault(group, []).append(name)
    rest = [name for name in trace.names if name not in owner]
    if rest:
        out.setdefault("other", []).extend(rest)
    return out


def log_trace(rec: rr.RecordingStream, trace: Trace, *, root: str = "traces",
              groups: Mapping[str, Iterable[str]] | None = None) -> None:
    """Log every channel of ``trace`` as a scalar series on the ``sim_time`` timeline.

    One entity per channel, ``root/<group>/<channel>``, sent as one column
    (``send_columns``), with static ``SeriesLines`` styling: series name
    ``"<channel> [<unit>]"`` (underscores shown as spaces) and a colour distinct within
    its group.

    Parameters
    ----------
    rec : rerun.RecordingStream
    trace : experiments.framework.trace.Trace
    root : str
        Entity path under which the groups go.
    groups : mapping of str to iterable of str, optional
        Group name (one plot each, e.g. ``"torque"``, ``"angle"``, ``"activation"``,
        ``"force"``) to channel names. Channels in no group go under ``root/other``.

    Raises
    ------
    ValueError
        A group names a channel the trace lacks, or two groups name one channel.
    """
    times = np.asarray(trace.time_s, dtype=float)
    for group, names in _grouped(trace, groups).items():
        for i, name in enumerate(names):
            entity = _path(root, _part(group), _part(name))
            rec.log(entity, rr.SeriesLines(names=_series_name(name, trace.units[name]),
                                           colors=_PALETTE[i % len(_PALETTE)]), static=True)
            if times.size:
                rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                                 columns=rr.Scalars.columns(scalars=trace[name]))


# --- MuJoCo scene ---------------------------------------------------------------------------


def decimate(time_s, rate_hz: float | None) -> np.ndarray:
    """Indices of the samples to show at ``rate_hz``: the first sample at or after each
    tick ``t0 + k / rate_hz`` up to the last sample (so no drift from a greedy walk).

    ``rate_hz=None`` keeps every sample. For a uniform time base of duration ``D`` and a rate
    below the sample rate this gives ``floor(D * rate_hz) + 1`` samples.
    """
    time_s = np.asarray(time_s, dtype=float)
    if time_s.ndim != 1:
        raise ValueError(f"time_s has shape {time_s.shape}: must be 1-D")
    if rate_hz is None or time_s.size == 0:
        return np.arange(time_s.size)
    if not rate_hz > 0:
        raise ValueError(f"rate_hz={rate_hz!r}: must be > 0 (or None for every sample)")
    if np.any(np.diff(time_s) < 0):
        raise ValueError("time_s must be non-decreasing")
    period = 1.0 / rate_hz
    n_ticks = int(np.floor((time_s[-1] - time_s[0]) / period * (1 + 1e-12))) + 1
    ticks = time_s[0] + period * np.arange(n_ticks)
    # tolerance so a sample that is a tick up to rounding is taken, not its successor
    idx = np.searchsorted(time_s, ticks - 1e-9 * period, side="left")
    return np.unique(idx[idx < time_s.size])


def activation_color(values) -> np.ndarray:
    """RGB (uint8, shape ``(n, 3)``) from blue at 0 to red at 1; values are clipped to [0, 1]."""
    v = np.clip(np.asarray(values, dtype=float), 0.0, 1.0)
    return np.round(np.stack([255 * v, np.zeros_like(v), 255 * (1 - v)], axis=-1)
                    ).astype(np.uint8)


def _xyzw(quat_wxyz) -> np.ndarray:
    return np.asarray(quat_wxyz, dtype=float)[..., [1, 2, 3, 0]]


def _geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    rgba = model.geom_rgba[g]
    mat = model.geom_matid[g]
    if mat >= 0 and np.allclose(rgba, _MJ_DEFAULT_RGBA):
        rgba = model.mat_rgba[mat]
    return np.round(np.clip(rgba, 0.0, 1.0) * 255).astype(np.uint8)


def _geom_archetype(model: mujoco.MjModel, g: int):
    """The Rerun archetype of geom ``g`` in its body frame, or ``None`` for other types."""
    gtype = model.geom_type[g]
    size = model.geom_size[g]
    pos = model.geom_pos[g]
    quat = model.geom_quat[g]
    common = {"quaternions": [_xyzw(quat)], "colors": [_geom_rgba(model, g)],
              "fill_mode": rr.components.FillMode.Solid}
    if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
        # MuJoCo: centred, axis along the geom's z, size = (radius, half-length).
        # Rerun: from z=0 to z=length in its own frame, so shift back by the half-length.
        axis = np.empty(9)
        mujoco.mju_quat2Mat(axis, quat)
        start = pos - axis.reshape(3, 3)[:, 2] * size[1]
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[start],
                             **common)
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[pos], **common)
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size[:3]], centers=[pos], **common)
    if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], centers=[pos], **common)
    if gtype == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size[:3]], centers=[pos], **common)
    return None


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int, prefix: str) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"{prefix}{i}"


def log_mujoco_scene(rec: rr.RecordingStream, model: mujoco.MjModel, time_s, qpos, *,
                     root: str = "world", rate_hz: float | None = 30.0,
                     lines: Sequence[tuple[str, str, str]] = (),
                     line_values: Mapping[str, np.ndarray] | None = None,
                     geom_groups: Iterable[int] | None = (0, 1, 2)) -> None:
    """Replay a ``qpos`` trajectory of ``model`` as moving bodies in a 3D view.

    For the samples picked by :func:`decimate` at ``rate_hz``, ``qpos`` is set and
    ``mujoco.mj_kinematics`` run; each body's frame in the world is logged as a
    ``Transform3D`` at ``root/<body>`` (one column per body). Each capsule, cylinder, box,
    sphere and ellipsoid geom is logged once, static, at ``root/<body>/<geom>`` in its body
    frame with its rgba. The world body is the identity and gets no transform.

    Parameters
    ----------
    rec : rerun.RecordingStream
    model : mujoco.MjModel
    time_s : array_like, shape (n,)
        Sample times (s).
    qpos : array_like, shape (n, nq)
        Joint positions; shape ``(n,)`` is accepted when ``nq == 1``.
    root : str
        Entity path of the world frame (logged static as right-handed, z up, like MuJoCo).
    rate_hz : float or None
        Frame rate of the replay; ``None`` logs every sample.
    lines : sequence of (name, site_a, site_b)
        Straight lines between two sites (e.g. a muscle's origin and insertion), logged per
        sample as ``LineStrips3D`` at ``root/lines/<name>``.
    line_values : mapping of str to array_like, optional
        Per line name, a value over ``time_s`` in [0, 1] (e.g. muscle activation) that colours
        its line from blue (0) to red (1); lines without one are grey.
    geom_groups : iterable of int or None
        Geom groups to draw (MuJoCo's viewer shows 0, 1, 2 by default); ``None`` draws all.

    Raises
    ------
    ValueError
        Shapes that do not match ``time_s`` or ``model.nq``, an unknown site or line name.
    """
    time_s = np.asarray(time_s, dtype=float)
    qpos = np.asarray(qpos, dtype=float)
    if qpos.ndim == 1 and model.nq == 1:
        qpos = qpos[:, None]
    if qpos.shape != (time_s.size, model.nq):
        raise ValueError(f"qpos has shape {qpos.shape}: expected ({time_s.size}, {model.nq}) "
                         f"(samples, model.nq)")
    site_ids = []
    for name, site_a, site_b in lines:
        ids = []
        for site in (site_a, site_b):
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
            if sid < 0:
                raise ValueError(f"line {name!r}: model has no site {site!r}")
            ids.append(sid)
        site_ids.append(ids)
    line_values = dict(line_values or {})
    unknown = set(line_values) - {name for name, _, _ in lines}
    if unknown:
        raise ValueError(f"line_values for {sorted(unknown)}, which are not in lines")
    for name, values in line_values.items():
        line_values[name] = np.asarray(values, dtype=float)
        if line_values[name].shape != time_s.shape:
            raise ValueError(f"line_values[{name!r}] has shape {line_values[name].shape}, "
                             f"time_s has {time_s.shape}")

    idx = decimate(time_s, rate_hz)
    n = idx.size
    data = mujoco.MjData(model)
    xpos = np.empty((n, model.nbody, 3))
    xquat = np.empty((n, model.nbody, 4))
    ends = np.empty((n, len(lines), 2, 3))
    for k, i in enumerate(idx):
        data.qpos[:] = qpos[i]
        mujoco.mj_kinematics(model, data)
        xpos[k] = data.xpos
        xquat[k] = data.xquat
        for j, (sa, sb) in enumerate(site_ids):
            ends[k, j, 0] = data.site_xpos[sa]
            ends[k, j, 1] = data.site_xpos[sb]

    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    groups = None if geom_groups is None else set(geom_groups)
    for g in range(model.ngeom):
        if groups is not None and model.geom_group[g] not in groups:
            continue
        if model.geom_rgba[g][3] == 0:
            continue
        archetype = _geom_archetype(model, g)
        if archetype is None:
            continue
        body = _name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g], "body")
        geom = _name(model, mujoco.mjtObj.mjOBJ_GEOM, g, "geom")
        rec.log(_path(root, _part(body), _part(geom)), archetype, static=True)

    if n == 0:
        return
    index = [rr.TimeColumn(TIMELINE, duration=time_s[idx])]
    for b in range(1, model.nbody):
        body = _name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body")
        rec.send_columns(_path(root, _part(body)), indexes=index,
                         columns=rr.Transform3D.columns(translation=xpos[:, b],
                                                        quaternion=_xyzw(xquat[:, b])))
    for j, (name, _, _) in enumerate(lines):
        if name in line_values:
            colors = activation_color(line_values[name][idx])
        else:
            colors = np.tile(np.array(_LINE_DEFAULT_RGB, dtype=np.uint8), (n, 1))
        rec.send_columns(_path(root, "lines", _part(name)), indexes=index,
                         columns=rr.LineStrips3D.columns(strips=list(ends[:, j]), colors=colors,
                                                         radii=np.full(n, _LINE_RADIUS_M)))


# --- layout and reading back ----------------------------------------------------------------


def blueprint(groups: Iterable[str], *, scene_root: str | None = "world",
              trace_root: str = "traces") -> rrb.Blueprint:
    """A layout that opens usefully: the 3D scene beside a column of plots, one per group.

    Parameters
    ----------
    groups : iterable of str
        Group names as given to :func:`log_trace` (a ``groups`` mapping works: its keys are
        used); add ``"other"`` to plot ungrouped channels.
    scene_root : str or None
        Root of :func:`log_mujoco_scene`'s entities; ``None`` for plots only.
    trace_root : str
        ``root`` given to :func:`log_trace`.
    """
    plots = [rrb.TimeSeriesView(origin=_path(trace_root, _part(g)), name=str(g)) for g in groups]
    views = []
    if scene_root is not None:
        views.append(rrb.Spatial3DView(origin=scene_root, name="scene"))
    if plots:
        views.append(rrb.Vertical(*plots))
    if not views:
        raise ValueError("blueprint with no groups and scene_root=None would be empty")
    layout = rrb.Horizontal(*views, column_shares=[3, 2]) if len(views) == 2 else views[0]
    return rrb.Blueprint(layout, rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"), rrb.TimePanel(state="expanded"))
