"""Describing-function predictions for the real PHANToM against its MuJoCo simulation.

Default wrist scenario of :mod:`experiments.onset.run` (behind the 200 N/m pad, spring
K = 17 N m/rad on q1, T = 1 ms, d = 1), each nonlinearity switched on alone in the simulation
(:func:`simulate`: the onset experiment's operating point and compiled servo on
``device=ideal`` with ``device_friction_nm`` and ``encoder_counts_per_rev`` set; the motor
limit, 0.129 N m, is always on):

``saturation``
    frictionless, exact encoder, started 0.15 rad off: the cycle's amplitude and frequency over
    the last seconds against :func:`experiments.analysis.describing.series_cycle` with
    ``control.saturation_nonlinearity``;
``friction``
    0.01 N m on every device joint, exact encoder: bisection on the initial offset between a
    run that decays and one that grows (first second against the last), the oscillation's
    amplitude in [0.5, 1.5] s of the two runs bracketing the threshold against
    :func:`experiments.analysis.describing.friction_cycle`;
``encoder``
    frictionless, 4096 counts a motor turn: the settled cycle against
    :func:`experiments.analysis.describing.encoder_cycle` and against the independent sampled
    loop run tick by tick with the quantiser
    (:func:`experiments.analysis.describing.sampled_encoder_run`);
``encoder+friction``
    both: whether friction suppresses the encoder's cycle.

``python -m experiments.onset.describing_check`` prints JSON lines; ``docs/theory.md``
tabulates them.
"""

from __future__ import annotations

import json
import math
import sys

import control
import numpy as np

from experiments.analysis import describing as dfm
from experiments.analysis.device_describing import crossing_frequency, envelope
from experiments.framework.config import build_config
from experiments.onset.config import OnsetConfig
from experiments.references.phantom import LoopModel
from experiments.scenes.phantom_loop import start_closed_loop
from experiments.scenes.phantom_loop_theory import operating_point
from humanarm.callbacks import HillMuscleCallbacks
from phantom.device.params import PhantomParams
from phantom.servo.compiled import make_servo

__all__ = ["ENCODER_STEP_RAD", "simulate", "main"]

_P = PhantomParams()
ENCODER_STEP_RAD = 1.0 / _P.joint_counts_per_rad[0]
"""q1's encoder count, ``2 pi / (4096 x 13.3)`` rad."""
MOTOR_LIMIT_NM = _P.motor_stall_torque_nm * _P.capstan_ratio[0]
_POINTS: dict = {}


def simulate(level: float, *, friction_nm: float = 0.0, encoder: bool = False,
             offset_rad: float = 0.002, duration_s: float = 4.0):
    """``(t, q1 - q1_0, status)`` of one closed-loop run of the default wrist scenario."""
    cfg = build_config(OnsetConfig, sets=("device=ideal", f"device_friction_nm={friction_nm}",
                                          f"encoder_counts_per_rev={4096 if encoder else 0}",
                                          f"initial_offset_rad={offset_rad}",
                                          f"duration_s={duration_s}"))
    model = cfg.model()
    key = (level, friction_nm)
    if key not in _POINTS:
        _POINTS[key] = operating_point(cfg, model, level)
    point = _POINTS[key]
    data, servo, controller = start_closed_loop(cfg, model, point)
    loop = make_servo(model, controller, **servo)
    with HillMuscleCallbacks():
        rec = loop.run(data, cfg.duration_s, max_abs_position=math.pi)
    return rec.time_s, rec.position[:, 0] - point.q1_rad, rec.status


def _saturation(loop, levels):
    sat = control.saturation_nonlinearity(MOTOR_LIMIT_NM)
    for level in levels:
        cycles = dfm.series_cycle(loop, loop.limb("wrist", level), sat,
                                  np.geomspace(MOTOR_LIMIT_NM, 10 * MOTOR_LIMIT_NM, 200))
        t, y, status = simulate(level, offset_rad=0.15, duration_s=10.0)
        yield {"case": "saturation", "level": level,
               "df": [{**c, "amplitude_rad": c["amplitude"] / loop.stiffness_nm_rad}
                      for c in cycles],
               "sim_amplitude_rad": envelope(t, y, 9.0, 10.0)[0],
               "sim_previous_amplitude_rad": envelope(t, y, 8.0, 9.0)[0],
               "sim_frequency_hz": crossing_frequency(t, y, 7.0, 10.0), "status": status}


def _friction(loop, levels, friction_nm=0.01):
    for level in levels:
        df = dfm.friction_cycle(loop, "wrist", level, friction_nm)
        lo, hi, runs = 0.005, 0.2, []
        while hi / lo > 1.1:
            mid = math.sqrt(lo * hi)
            t, y, status = simulate(level, friction_nm=friction_nm, offset_rad=mid)
            a0, a1 = envelope(t, y, 0.5, 1.5)[0], envelope(t, y, 3.0, 4.0)[0]
            grows = status != "ok" or a1 > a0
            runs.append({"offset_rad": mid, "amplitude_rad": a0, "end_amplitude_rad": a1,
                         "grows": grows, "frequency_hz": crossing_frequency(t, y, 0.5, 2.0)})
            lo, hi = (lo, mid) if grows else (mid, hi)
        yield {"case": "friction", "level": level, "df": df, "runs": runs}


def _encoder(loop, levels, friction_nm=0.0):
    for level in levels:
        limb = loop.limb("wrist", level)
        t, y, status = simulate(level, friction_nm=friction_nm, encoder=True, duration_s=10.0)
        ind = dfm.sampled_encoder_run(loop, limb, ENCODER_STEP_RAD, 10.0)
        ti = np.arange(ind.size) * loop.period_s
        yield {"case": "encoder" + ("+friction" if friction_nm else ""), "level": level,
               "df": dfm.encoder_cycle(loop, limb, ENCODER_STEP_RAD),
               "sim_amplitude_rad": envelope(t, y, 9.0, 10.0)[0],
               "sim_previous_amplitude_rad": envelope(t, y, 8.0, 9.0)[0],
               "sim_mean_rad": envelope(t, y, 9.0, 10.0)[1],
               "sim_frequency_hz": crossing_frequency(t, y, 8.0, 10.0),
               "independent_amplitude_rad": envelope(ti, ind, 9.0, 10.0)[0],
               "independent_frequency_hz": crossing_frequency(ti, ind, 8.0, 10.0),
               "status": status}


def main(argv=None) -> None:
    cases = (argv if argv is not None else sys.argv[1:]) or ["saturation", "friction",
                                                              "encoder", "encoder+friction"]
    loop = LoopModel(stiffness_nm_rad=17.0)
    runners = {"saturation": lambda: _saturation(loop, (0.8, 1.0)),
               "friction": lambda: _friction(loop, (0.7, 0.8, 1.0)),
               "encoder": lambda: _encoder(loop, (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)),
               "encoder+friction": lambda: _encoder(loop, (0.2, 0.4), friction_nm=0.01)}
    for case in cases:
        if case not in runners:
            raise SystemExit(f"case {case!r}: allowed {', '.join(runners)}")
        for row in runners[case]():
            print(json.dumps(row, default=float), flush=True)


if __name__ == "__main__":
    main()
