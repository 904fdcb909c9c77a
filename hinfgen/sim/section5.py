"""The paper's section 5 claims, measured on a simulated run (``hinfgen simulate --paper``).

Section 5 ran the H∞ PID designed on "a very simplified model that only takes into
account diagonal terms" on the RM-10, whose actuators have "a dead zone because of
friction" that was "not compensated", and reports from Figs. 2-4:

(a) "the performance is acceptable for all axes, with small errors in both angular
    positions and velocities";
(b) "the position error does not tend to zero despite of the integral action";
(c) "some control signals, whose magnitudes increase until their respective actuators
    leave their dead zones".

:func:`claims` measures the numbers behind each on one :class:`loop.LawRun`: per
joint the largest |e| (and its share of the joint's travel), |e| at the end and
whether the joint still moves in the last ``window`` seconds, and for (c) every
break-away of a joint held for at least ``MIN_STICK`` after the reference has
stopped: the time of the last one and the ramp of the commanded torque (N m/s, a
straight-line fit) over the stuck interval before it (its sign: the direction the
joint then breaks away in, against gravity or with it). A joint counts as stuck where the plant's
friction holds it (``LawRun.held``): the CasADi plant's Karnopp logic holds it exactly (``q̇ = 0``,
``plant.Integrator``); MuJoCo's frictionloss holds it inside its band while it creeps
(``plant_mujoco.MujocoIntegrator.held``), so there "moves at end" means slides, and the drift column
shows the creep.
"""

from __future__ import annotations

import numpy as np

#: Seconds at the end of the run in which "still moves" and the final drift are judged.
END_WINDOW = 1.0
#: A stuck interval shorter than this (s) is part of stick-slip creeping, not a hold-then-break-away.
MIN_STICK = 0.1


def _stuck_intervals(stuck: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) sample ranges of consecutive True values."""
    edges = np.diff(np.concatenate([[0], stuck.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def _ramp(t: np.ndarray, tau: np.ndarray) -> float:
    """Slope of the least-squares line through ``(t, tau)`` (N m/s)."""
    centred = t - t.mean()
    return float(centred @ (tau - tau.mean()) / (centred @ centred))


def joint_claims(run, travel: np.ndarray, transition: float, window: float = END_WINDOW) -> list[dict]:
    """Per joint: ``max_abs_e``, ``travel_share``, ``final_abs_e``, ``end_drift`` (|Δe| over the last
    ``window`` s), ``moves_at_end``, ``breakaways`` (after ``transition``), ``last_breakaway`` (s or None),
    ``ramp`` (N m/s before it, or over the final stuck interval when it never broke away) and
    ``stuck_at_end``."""
    t, e, tau = run.t, run.e, run.tau_cmd
    end = t >= t[-1] - window
    shortest = max(2, int(round(MIN_STICK / run.dt)))
    out = []
    for i in range(e.shape[1]):
        stuck = run.held[:, i]
        intervals = [(a, b) for a, b in _stuck_intervals(stuck) if t[b - 1] >= transition and b - a >= shortest]
        releases = [(a, b) for a, b in intervals if b < len(t)]  # followed by a break-away
        last = releases[-1] if releases else None
        ramp_interval = last or (intervals[-1] if intervals else None)
        ramp = None if ramp_interval is None else _ramp(t[slice(*ramp_interval)], tau[slice(*ramp_interval), i])
        out.append(
            {
                "max_abs_e": float(np.max(np.abs(e[:, i]))),
                "travel_share": float(np.max(np.abs(e[:, i])) / travel[i]) if travel[i] > 0 else None,
                "final_abs_e": float(abs(e[-1, i])),
                "end_drift": float(np.max(e[end, i]) - np.min(e[end, i])),
                "moves_at_end": bool(not np.all(stuck[end])),
                "stuck_at_end": bool(stuck[-1]),
                "breakaways": len(releases),
                "last_breakaway": None if last is None else float(t[last[1]]),
                "ramp": ramp,
            }
        )
    return out


def claims(run, scenario, friction) -> dict:
    """The three claims with their numbers (``friction``: the plant's ``friction.Friction``)."""
    n = run.e.shape[1]
    q0, qf = scenario.reference_postures(n)
    joints = joint_claims(run, np.abs(qf - q0), scenario.transition)
    worst_a = max(range(n), key=lambda i: joints[i]["max_abs_e"])
    final = [j["final_abs_e"] for j in joints]
    ramps = [j["ramp"] for j in joints]
    return {
        "joints": joints,
        "a_max_abs_e": joints[worst_a]["max_abs_e"],
        "a_worst_joint": worst_a + 1,
        "a_max_travel_share": max(j["travel_share"] or 0.0 for j in joints),
        "b_final_abs_e": max(final),
        "b_worst_joint": int(np.argmax(final)) + 1,
        "b_joints_stuck_at_end": [i + 1 for i, j in enumerate(joints) if j["stuck_at_end"]],
        "c_joints_with_breakaway": [i + 1 for i, j in enumerate(joints) if j["breakaways"]],
        "c_max_ramp": max((abs(r) for r in ramps if r is not None), default=None),
        "dead_zone": friction.dead_zone.tolist(),
        "static": friction.static.tolist(),
    }


def _joints(numbers: list[int]) -> str:
    return ("joint " if len(numbers) == 1 else "joints ") + ", ".join(map(str, numbers))


def _fmt(v, spec=".3g") -> str:
    return "–" if v is None else format(v, spec)


def markdown(result: dict, t_end: float) -> list[str]:
    """The "Section 5, claim by claim" section of summary.md."""
    j = result["joints"]
    out = [
        "## Section 5, claim by claim",
        "",
        "Controller: the H∞ PID designed on the diagonal model (section 5); plant: the full model with the drives' "
        "friction and actuator dead zones (not compensated).",
        "",
        "| joint | max \\|e\\| (rad) | of travel | \\|e(end)\\| (rad) | drift in last 1 s (rad) | moves at end "
        "| break-aways after the reference stops | last break-away (s) | torque ramp before it (N m/s) "
        "| dead zone + static (N m) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i, row in enumerate(j):
        share = "–" if row["travel_share"] is None else f"{100 * row['travel_share']:.2g} %"
        out.append(
            f"| {i + 1} | {_fmt(row['max_abs_e'])} | {share} | {_fmt(row['final_abs_e'])} | "
            f"{_fmt(row['end_drift'])} | {'yes' if row['moves_at_end'] else 'no (stuck)'} | "
            f"{row['breakaways']} | {_fmt(row['last_breakaway'], '.4g')} | {_fmt(row['ramp'])} | "
            f"{result['dead_zone'][i] + result['static'][i]:.3g} |"
        )
    stuck = result["b_joints_stuck_at_end"]
    broke = result["c_joints_with_breakaway"]
    out += [
        "",
        f'- (a) paper: "small errors" on all axes. Measured: the largest |e| is {result["a_max_abs_e"]:.3g} rad (joint '
        f"{result['a_worst_joint']}), at most {100 * result['a_max_travel_share']:.2g} % of a joint's travel.",
        f'- (b) paper: the position error "does not tend to zero despite of the integral action". Measured: at t = {t_end:g} s the largest |e| is {result["b_final_abs_e"]:.3g} '
        f"rad (joint {result['b_worst_joint']}); "
        + (
            f"{_joints(stuck)} {'is' if len(stuck) == 1 else 'are'} stuck there (|e| from "
            f"{min(j[i - 1]['final_abs_e'] for i in stuck):.2g} to {max(j[i - 1]['final_abs_e'] for i in stuck):.2g} "
            "rad), held by friction and the dead zone while the integral charges."
            if stuck
            else "no joint is stuck at the end."
        ),
        '- (c) paper: control signals "increase until their respective actuators leave their dead zones". Measured: '
        + (
            f"{_joints(broke)} broke away after the reference stopped, the command ramping at up "
            f"to {result['c_max_ramp']:.3g} N m/s while stuck."
            if broke
            else "no joint broke away after the reference stopped"
            + (
                f" (the command ramps at up to {result['c_max_ramp']:.3g} N m/s on the stuck joints)."
                if result["c_max_ramp"] is not None
                else "."
            )
        ),
        "",
    ]
    return out
