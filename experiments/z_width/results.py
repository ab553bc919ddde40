"""The z-width experiment's section of ``results.md`` (:mod:`experiments.document`): the
question, the discussion written from the run's ``summary.json``, and the figure."""

from __future__ import annotations

from experiments.framework.headline import value_text

__all__ = ["SECTIONS", "z_width_account"]

_v = value_text


def _curve(s: dict, scene: str, level, strategy: str) -> dict | None:
    return next((c for c in s["curves"] if c["scene"] == scene and c["level"] == level
                 and c["strategy"] == strategy), None)


def z_width_account(s: dict, runs: dict) -> list[str]:
    lines = []
    a = s["agreement_1dof"]
    if a["agrees"] is not None:
        lines.append(
            f"On the 1-DOF device (delay {a['delay_samples']}) the fixed wall's simulated "
            f"boundary is the exact sampled-data theory's within "
            f"{_v(100 * a['max_abs_sim_over_theory_minus_1'])} % at every wall damping and "
            f"limb state (held to {100 * a['tolerance']:g} %).")
    bare = _curve(s, "1dof", "bare", "fixed")
    if bare:
        at = ", ".join(f"{b:g}" for b in bare["colgate_schenkel_within_1pct_at"]) or "none"
        lines.append(
            f"Colgate and Schenkel's b > KT/2 + |B| is a passivity condition: on the bare "
            f"device it is the stability boundary within 1 % only at B = {at} N s/m; for "
            f"B > 0 passivity loses |B| while the stable K grows with B (the widest, "
            f"{_v(bare['widest_k'], 'N/m')}, at B = {_v(bare['widest_at_damping'], 'N s/m')}).")
    for c in s["curves"]:
        if c["strategy"] != "fixed":
            continue
        guarded = _curve(s, c["scene"], c["level"], "passivity")
        if guarded is None:
            continue
        beyond = [u for u in guarded["unbracketed"] if u["note"].startswith("stable")]
        text = (f"{c['label']}: widest stable K {_v(c['widest_k'], c['k_unit'])}; with the "
                f"passivity controller ")
        if guarded["widest_k"] is not None:
            text += f"{_v(guarded['widest_k'], c['k_unit'])}"
        else:
            text += "no boundary found"
        if beyond:
            text += f" (stable as far as searched at {len(beyond)} of " \
                    f"{len(guarded['points'])} dampings)"
        lines.append(text + ".")
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "z_width": (
        "Z-width: what (K, B) can each strategy render stably?",
        "What (K, B) can each strategy render stably, relaxed and co-contracted?",
        z_width_account, "z_width.png"),
}
