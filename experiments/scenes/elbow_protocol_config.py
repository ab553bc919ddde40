"""The seed's elbow protocol's parameters (:class:`ElbowProtocolConfig`): the elbow, its muscles
and tendons, the co-contraction phases and ramps, the integrator and the limit-cycle analysis;
shared by the elbow experiment (:mod:`experiments.elbow_cocontraction.run`), the integrator
study and the seed map."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from experiments.framework.budgets import Size, run_sizes
from experiments.framework.config_fields import param
from humanarm.catalog import ECCENTRIC_READINGS, INTEGRATORS, TENDON_LAWS
from humanarm.dynamics import ACT_UPDATES

if TYPE_CHECKING:
    from experiments.analysis.protocols import ElbowProtocol
    from humanarm.elbow import ElbowPreset

__all__ = ["ElbowProtocolConfig"]


@dataclass(frozen=True)
class ElbowProtocolConfig:
    """Every parameter of the seed's elbow protocol (SI units)."""

    model_file: str | None = param(None, "MJCF of the elbow (auto: models/human_elbow); must "
                                   "name joint elbow, body forearm and its actuators")
    tendon: str = param("linear", "series tendon law", choices=TENDON_LAWS)
    eccentric: str = param("plateau", "reading of the lengthening branch's p",
                           choices=ECCENTRIC_READINGS)
    integrator: str = param("rk4", "MuJoCo integrator", choices=INTEGRATORS)
    timestep_s: float = param(0.001, "physics timestep", unit="s", gt=0, le=0.05)
    act_update: str = param("explicit", "how muscle act states are advanced (exact: zero-order"
                            " hold, not with rk4)", choices=ACT_UPDATES)
    muscle_strength_n: float = param(5000.0, "maximal isometric force of each muscle", unit="N",
                                     gt=0)
    cocontraction: tuple[float, ...] = param((0.0, 0.5, 1.0), "co-contraction level of each"
                                             " phase", ge=0, le=1)
    phase_duration_s: float = param(6.0, "duration of each co-contraction phase", unit="s", gt=0)
    torque_amplitude_nm: float = param(2.8, "amplitude of the applied torque ramp", unit="N m",
                                       ge=0, le=10)
    ramp_period_s: float = param(6.0, "period of the torque triangle", unit="s", gt=0)
    linear_tendon_k: float = param(2000.0, "linear tendon stiffness", unit="N/m", gt=0)
    quartic_tendon_k: float | None = param(None, "quartic tendon k (auto: equal stretch to the "
                                           "linear tendon at muscle_strength_n)", unit="N/m^4",
                                           gt=0)
    eccentric_p: float = param(0.2, "shaping parameter p of the lengthening branch", gt=0, lt=1)
    hill_af: float = param(0.25, "Hill constant af", gt=0)
    vmax_m_s: float = param(2.64, "maximal shortening speed", unit="m/s", gt=0)
    filter_cutoff_rad_s: float = param(5.0, "-3 dB cut-off of the velocity filter",
                                       unit="rad/s", gt=0)
    tau_act_s: float = param(0.010, "activation time constant", unit="s", gt=0)
    tau_deact_s: float = param(0.040, "deactivation time constant", unit="s", gt=0)
    inertia_kg_m2: float = param(0.07, "forearm and hand inertia about the elbow",
                                 unit="kg m^2", gt=0.0555)
    stiffness_nm_rad: float = param(1.0, "passive joint stiffness KP", unit="N m/rad", ge=0)
    damping_nms_rad: float = param(0.3, "passive joint damping BP", unit="N m s/rad", ge=0)
    moment_arm_m: float = param(0.059, "constant moment arm of both muscles", unit="m", gt=0)
    sample_rate_hz: float = param(1000.0, "rate of the recorded trace", unit="Hz", gt=0)
    settle_s: float = param(2.0, "start of each phase left out of its analysis", unit="s", ge=0)
    highpass_hz: float = param(1.0, "high-pass cut-off before limit-cycle detection", unit="Hz",
                               gt=0)
    corner_settle_s: float = param(0.25, "time after each ramp corner left out of the "
                                   "limit-cycle analysis", unit="s", ge=0)
    lc_edge_s: float = param(0.25, "end of the record left out after high-pass filtering",
                             unit="s", ge=0)
    lc_rate_tolerance_per_s: float = param(0.05, "largest |growth rate| of an oscillation "
                                           "still counted as sustained", unit="1/s", gt=0)
    lc_min_angle_rad: float = param(1e-4, "smallest angle oscillation counted as a limit cycle",
                                    unit="rad", gt=0)
    lc_min_force_n: float = param(10.0, "smallest muscle-force oscillation counted (forced "
                                  "ringing of lightly damped modes stays below)", unit="N",
                                  gt=0)
    scene_rate_hz: float = param(30.0, "rate of the 3D elbow in the Rerun recording", unit="Hz",
                                 gt=0)

    def __post_init__(self):
        if self.model_file is not None:
            from humanarm.elbow import check_elbow_file

            check_elbow_file(self.model_file)
            try:  # MuJoCo's own checks (masses, inertias, actuator types) before any run
                self.model()
            except ValueError as exc:
                first = " ".join(str(exc).split()) or type(exc).__name__
                raise ValueError(f"model_file={self.model_file}: MuJoCo cannot compile it with "
                                 f"this config ({first})") from None
        if self.act_update == "exact" and self.integrator == "rk4":
            raise ValueError("act_update=exact: needs integrator euler, implicit or "
                             "implicitfast (MuJoCo's rk4 integrates act itself)")
        if self.settle_s >= self.phase_duration_s:
            raise ValueError(f"settle_s={self.settle_s}: must be < phase_duration_s="
                             f"{self.phase_duration_s}")
        steps = self.phase_duration_s / self.timestep_s
        if not steps >= 16:
            raise ValueError(f"phase_duration_s={self.phase_duration_s}: must hold at least 16 "
                             f"steps of timestep_s={self.timestep_s}")
        if not self.ramp_period_s >= 4 * self.timestep_s:
            raise ValueError(f"ramp_period_s={self.ramp_period_s}: must be at least 4 "
                             f"timesteps ({4 * self.timestep_s:g} s)")
        rate = self.recorded_rate_hz
        if rate * (self.phase_duration_s - self.settle_s) < 16:
            raise ValueError(f"sample_rate_hz={self.sample_rate_hz}: records {rate:.3g} "
                             f"samples/s, fewer than 16 in the analysed part of a phase")
        if not self.highpass_hz < 0.5 * rate:
            raise ValueError(f"highpass_hz={self.highpass_hz}: must be below the Nyquist "
                             f"frequency {0.5 * rate:g} Hz of the recorded trace")

    @property
    def record_every(self) -> int:
        """Physics steps per recorded sample: ``sample_rate_hz`` rounded to the step grid."""
        every = 1.0 / (self.sample_rate_hz * self.timestep_s)
        return max(1, int(round(every))) if every < 2**62 else 2**62

    @property
    def recorded_rate_hz(self) -> float:
        """The rate the trace is recorded at: ``1 / (record_every h)``, at most ``1 / h``."""
        return 1.0 / (self.record_every * self.timestep_s)

    def sizes(self) -> list[Size]:
        """Steps, samples, corners, scene frames and memory of the run (:func:`check_sizes`)."""
        keys = ("phase_duration_s", "timestep_s")
        phases = len(self.cocontraction)
        steps = phases * self.phase_duration_s / self.timestep_s
        duration = phases * self.phase_duration_s
        return [*run_sizes(steps, steps / self.record_every, 1, keys,
                           point_keys=("cocontraction",)),
                Size("samples", 2 * duration / self.ramp_period_s,
                     ("phase_duration_s", "ramp_period_s"), "torque-ramp corners"),
                Size("samples", duration * self.scene_rate_hz,
                     ("phase_duration_s", "scene_rate_hz"), "3D scene frames")]

    @property
    def tendon_k(self) -> float:
        if self.tendon == "linear":
            return self.linear_tendon_k
        if self.quartic_tendon_k is not None:
            return self.quartic_tendon_k
        from humanarm.tendon import quartic_k_matching

        return quartic_k_matching(self.linear_tendon_k, self.muscle_strength_n)

    def preset(self) -> ElbowPreset:
        from humanarm.elbow import ElbowPreset
        from humanarm.muscle import HillMuscle

        muscle = HillMuscle(
            max_force_n=self.muscle_strength_n, vmax_m_s=self.vmax_m_s, hill_af=self.hill_af,
            eccentric_p=self.eccentric_p, eccentric=self.eccentric,
            filter_cutoff_rad_s=self.filter_cutoff_rad_s, tau_act_s=self.tau_act_s,
            tau_deact_s=self.tau_deact_s, tendon=self.tendon, tendon_k=self.tendon_k,
            act_update=self.act_update)
        return ElbowPreset(inertia_kg_m2=self.inertia_kg_m2, stiffness_nm_rad=self.stiffness_nm_rad,
                           damping_nms_rad=self.damping_nms_rad, moment_arm_m=self.moment_arm_m,
                           muscle=muscle)

    def protocol(self) -> ElbowProtocol:
        from experiments.analysis.protocols import ElbowProtocol

        return ElbowProtocol(cocontraction=self.cocontraction,
                             phase_duration_s=self.phase_duration_s,
                             torque_amplitude_nm=self.torque_amplitude_nm,
                             ramp_period_s=self.ramp_period_s)

    def resolved(self) -> ElbowProtocolConfig:
        """This config with derived values (the quartic k) written in."""
        from dataclasses import replace

        from humanarm.tendon import quartic_k_matching

        out = self
        if self.quartic_tendon_k is None:
            out = replace(out, quartic_tendon_k=quartic_k_matching(
                self.linear_tendon_k, self.muscle_strength_n))
        if self.model_file is not None:
            out = replace(out, model_file=str(Path(self.model_file).resolve()))
        return out

    def model(self):
        """The compiled elbow of this config."""
        from humanarm.elbow import elbow_model

        return elbow_model(self.preset(), integrator=self.integrator, timestep_s=self.timestep_s,
                           model_file=self.model_file)
