"""The device an onset run uses, and what theory predicts for it without simulating.

The device (``device`` of :class:`experiments.onset.config.OnsetConfig`):

``realistic`` (default)
    the PHANToM with its published nonlinearities: Coulomb friction 0.01 N m and viscous
    damping 0.0005 N m s/rad at each joint (the model's own values, Cavusoglu et al. 2002 as
    transcribed in :class:`phantom.device.params.PhantomParams`); the encoders' 4096 counts a motor
    revolution (Sensable's 1024-line quadrature encoders) through the capstans (13.3 at the
    yaw joint ``q1``, 11.2 at shoulder and elbow), a count of ``2 pi / (4096 x 13.3)`` =
    1.153e-4 rad at ``q1``, read as the incremental counter does (rounded down, the servo's
    ``encoder_resolution``); the motor's torque limit, the model's ``ctrlrange`` of 0.129 N m
    (the Maxon RE25's stall torque: the peak the amplifier drives in a tick; the continuous
    0.0286 N m is a thermal rating over minutes, settable through ``motor_torque_limit_nm``).
    A run starts 0.05 rad off.
``ideal``
    the linear device the theory describes, as before this key existed: the same viscous
    damping and motor limit, no friction, an exact encoder, a start 2 mrad off.

``device_friction_nm``, ``encoder_counts_per_rev``, ``motor_torque_limit_nm`` and
``initial_offset_rad`` override the device's value one by one (``none``: the device's). The
servo runs on ``q1`` alone, so its encoder and motor limit are ``q1``'s; friction is on every
device joint.

Why the realistic device starts 0.05 rad off: friction makes the onset depend on how large the
disturbance is. Friction's describing function is a damper ``4 f_c / (pi w A)`` that weakens as
the amplitude ``A`` grows, so above the linear onset an oscillation decays below a threshold
amplitude and grows above it (to the motor limit's stable cycle); the threshold falls with the
co-contraction (DF: 73 mrad at 0.7, 48 mrad at 1 for the default wrist). From 2 mrad no onset
is found up to co-contraction 1 (small disturbances stick); 0.05 rad (about 11 mm at the
thimble) is the smallest of :data:`DF_OFFSETS_RAD` from which the default wrist shows one. The
summary gives the describing functions' onset for each of :data:`DF_OFFSETS_RAD`, and the
simulated verdict at the top level from 2 mrad, so the offset's effect is in every run.

What the summary reports beside the simulation (:func:`device_report`), for the spring: the
ideal device's linear onset by the independent model of :mod:`experiments.references.phantom`
(Cavusoglu's PHANToM and the limb's analytic linearisation, no MuJoCo: ``onset_independent``;
MuJoCo's own linearisation is :func:`experiments.scenes.phantom_loop_theory.theory_at`), and the
describing
functions of the device that runs, on that independent loop
(:func:`experiments.analysis.device_describing.device_radius`: friction, encoder and motor limit
together): the onset for the run's start (``onset_df``) and for each of
:data:`DF_OFFSETS_RAD`, at each sweep level whether the start lasts (``df_existence`` against
the simulated verdicts) and the predicted cycles, and (``cycle_check``) the stable cycle at the
top level against a run of ``cycle_check_s`` started beside it.
"""

from __future__ import annotations

import time
from dataclasses import replace

import mujoco

from experiments.analysis import device_describing as dfm
from experiments.onset.config import OnsetConfig
from experiments.references.phantom import independent_onset
from experiments.scenes.phantom_device import device_of, loop_model, nonlinearities

__all__ = ["DF_OFFSETS_RAD", "predictions", "existence", "cycle_check", "small_start",
           "device_report"]

#: start offsets (rad) at which the describing functions' onset is reported: where the
#: simulated onset (at one offset) holds and where not
DF_OFFSETS_RAD = (0.002, 0.01, 0.02, 0.05, 0.1, 0.2)


def predictions(config: OnsetConfig, device: dict, levels, gains: dict | None = None) -> dict:
    """What theory says without simulating, for the summary.

    ``independent``: the onset of the ideal device's linear loop built from the published
    equations (:func:`experiments.references.phantom.independent_onset`, no MuJoCo).
    ``describing``: the describing functions of the device that runs (friction, encoder, motor
    limit together, :func:`experiments.analysis.device_describing.device_radius`) on the same
    independent loop: the onset for a start of ``offset_rad`` (``onset``) and for each of
    :data:`DF_OFFSETS_RAD` (``onset_by_offset``), and at each sweep level whether that start
    lasts (grows, or decays onto a stable cycle:
    :func:`experiments.analysis.device_describing.start_oscillates`; each start and level
    once) and the predicted cycles
    (unstable: friction's threshold; stable: the motor limit's,
    :func:`experiments.analysis.device_describing.device_cycles`); ``small_start_lasts``,
    whether a start of ``DF_OFFSETS_RAD[0]`` lasts at the top level (:func:`device_report`'s
    small start; ``None`` when that is the run's own start).
    The theory is the spring's (for ``controller=wall``: its engaged side, a bound; for a
    user's controller the spring of its linearised law, ``gains``).
    """
    loop = loop_model(config, gains)
    nl = nonlinearities(device)
    preset = config.limb_preset
    start = time.perf_counter()
    independent = independent_onset(loop, config.limb, config.limb_preset, tolerance=1e-4)
    independent = {k: independent[k] for k in ("status", "onset", "bracket", "frequency_hz",
                                                "reason", "intervals")}
    known: dict[tuple[float, float], bool] = {}   # the same start at the same level: once

    def lasts(level: float, amplitude_rad: float) -> bool:
        key = (float(level), float(amplitude_rad))
        if key not in known:
            known[key] = dfm.start_oscillates(loop, loop.limb(config.limb, level, preset),
                                              amplitude_rad, nl)
        return known[key]

    onsets = {a: dfm.device_onset(loop, config.limb, nl, a, preset, tolerance=1e-3,
                                  lasts=lasts)
              for a in dict.fromkeys((config.offset_rad, *DF_OFFSETS_RAD))}
    onset = onsets[config.offset_rad]
    by_offset = [{"offset_rad": a, **{k: v for k, v in onsets[a].items()
                                      if k in ("onset", "reason")}} for a in DF_OFFSETS_RAD]
    per_level = []
    for x in levels:
        limb = loop.limb(config.limb, x, preset)
        rho, freq = dfm.device_radius(loop, limb, config.offset_rad, nl)
        per_level.append({"level": x, "start_lasts": lasts(x, config.offset_rad),
                          "start_radius": rho, "start_frequency_hz": freq,
                          "cycles": dfm.device_cycles(loop, limb, nl)})
    small = (lasts(per_level[-1]["level"], DF_OFFSETS_RAD[0])
             if per_level and config.offset_rad != DF_OFFSETS_RAD[0] else None)
    return {"independent": independent, "small_start_lasts": small,
            "describing": {"nonlinearities": {"friction_nm": nl.friction_nm,
                                              "torque_limit_nm": nl.torque_limit_nm,
                                              "resolution_rad": nl.resolution_rad},
                           "offset_rad": config.offset_rad, **onset,
                           "onset_by_offset": by_offset, "levels": per_level},
            "wall_time_s": time.perf_counter() - start}


def existence(points: list[dict], describing: dict) -> dict:
    """The describing functions' verdict on the start (lasts or not) against the simulation's
    (unstable or not) at each sweep level."""
    pairs = [(p["unstable"], d["start_lasts"]) for p, d in zip(points, describing["levels"],
                                                               strict=True)]
    return {"agreed": sum(a == b for a, b in pairs), "levels": len(pairs),
            "disagreeing_levels": [p["level"] for p, (a, b) in zip(points, pairs, strict=True)
                                   if a != b]}


def cycle_check(config: OnsetConfig, model: mujoco.MjModel, describing: dict,
                simulate) -> dict:
    """The describing functions' stable cycle at the sweep's top level against the simulation.

    ``simulate(config, model, level)`` is the run
    (:func:`experiments.scenes.phantom_loop.simulate_level`). The run starts ``q1`` 10 % beyond the
    predicted amplitude (so it settles onto the cycle within the run) and lasts
    ``cycle_check_s``; the simulated amplitude is half the peak-to-peak of ``q1`` over the last
    second (and the second before, to show it has settled), the frequency from the mean
    crossings of the last three seconds.
    """
    top = describing["levels"][-1]
    stable = [c for c in top["cycles"] if c["stable"]]
    out = {"level": top["level"], "checked": False, "reason": None}
    if config.cycle_check_s <= 0:
        return {**out, "reason": "cycle_check_s = 0"}
    if not stable:
        return {**out, "reason": f"no stable cycle predicted at co-contraction "
                                 f"{top['level']:g}"}
    df = stable[-1]
    offset = min(0.2, 1.1 * df["amplitude_rad"])
    cfg = replace(config, initial_offset_rad=offset, duration_s=config.cycle_check_s,
                  verdict_settle_s=0.5 * config.cycle_check_s)
    run = simulate(cfg, model, top["level"])
    rec = run.pop("record")
    t, y = rec.time_s, rec.position[:, 0] - run["q1_0"]
    end = float(t[-1])
    amp = dfm.envelope(t, y, end - 1.0, end + 1.0)[0]
    freq = dfm.crossing_frequency(t, y, max(0.0, end - 3.0), end + 1.0)
    return {**out, "checked": run["status"] != "diverged", "offset_rad": offset,
            "duration_s": config.cycle_check_s, "status": run["status"],
            "df_amplitude_rad": df["amplitude_rad"], "df_frequency_hz": df["frequency_hz"],
            "sim_amplitude_rad": amp,
            "sim_previous_amplitude_rad": dfm.envelope(t, y, end - 2.0, end - 1.0)[0],
            "sim_frequency_hz": freq,
            "amplitude_error": df["amplitude_rad"] / amp - 1.0,
            "frequency_error": df["frequency_hz"] / freq - 1.0,
            **{k: run[k] for k in ("wall_time_s", "detector_wall_time_s")}}


def small_start(config: OnsetConfig, model: mujoco.MjModel, levels, simulate) -> dict | None:
    """The sweep's top level run from a start of ``DF_OFFSETS_RAD[0]`` (2 mrad), when the
    run's own start is another (else ``None``): the simulated half of the summary's
    ``small_start``. It needs no prediction, so the run starts it beside its bisection."""
    if config.offset_rad == DF_OFFSETS_RAD[0]:
        return None
    run = simulate(replace(config, initial_offset_rad=DF_OFFSETS_RAD[0]), model, levels[-1])
    return {"level": levels[-1], "offset_rad": DF_OFFSETS_RAD[0], "status": run["status"],
            "unstable": run["unstable"], "growth_rate_per_s": run["growth_rate_per_s"],
            **{k: run[k] for k in ("wall_time_s", "detector_wall_time_s")}}


_SIMULATE_HERE = object()


def device_report(config: OnsetConfig, model: mujoco.MjModel, levels, points: list[dict],
                  simulate, gains: dict | None = None, *, predicted: dict | None = None,
                  small=_SIMULATE_HERE) -> dict:
    """The summary's device part: the device, the predictions (the law's ``K`` and ``B`` from
    ``gains``, else the config's), their existence verdicts against the sweep's ``points``, the
    cycle check and the top level from a 2 mrad start (``small_start``, when the run's own
    start is another), with their wall times. ``predicted``: :func:`predictions` for the same
    ``config``, ``levels`` and ``gains`` if already computed (the run computes them beside its
    sweep); given, nothing here needs python-control, so the checks run in a process that
    has not imported it. ``small``: :func:`small_start` if already run (the run runs it beside
    its bisection); else it is simulated here."""
    device = device_of(config, model)
    if predicted is None:
        predicted = predictions(config, device, levels, gains)
    describing = predicted["describing"]
    t0 = time.perf_counter()
    check = cycle_check(config, model, describing, simulate)
    if small is _SIMULATE_HERE:
        small = small_start(config, model, levels, simulate)
    if small is not None:
        small = {**small, "df_start_lasts": predicted["small_start_lasts"]}
    return {"device": device, "predicted": predicted, "describing": describing,
            "df_existence": existence(points, describing), "cycle_check": check,
            "small_start": small, "predictions_s": predicted["wall_time_s"],
            "checks_s": time.perf_counter() - t0}
