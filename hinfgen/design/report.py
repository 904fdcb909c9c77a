"""Human-readable report of a :class:`~hinfgen.design.gains.Design` (``hinfgen gains``)."""

from __future__ import annotations

import numpy as np

from .certificate import sampled_data_check
from .gains import Design


def _g(v: float) -> str:
    """Six significant digits, no noise: 6.249999999999999 -> 6.25, -0.0 -> 0."""
    v = float(v)
    if abs(v) < 1e-13:
        v = 0.0
    return f"{v:.6g}"


def _scalar_identity(X: np.ndarray) -> float | None:
    """c if X == c I (to round-off), else None."""
    c = float(np.mean(np.diag(X)))
    if np.max(np.abs(X - c * np.eye(X.shape[0]))) <= 1e-12 * max(1.0, abs(c)):
        return c
    return None


def _mat(X: np.ndarray, indent: int) -> str:
    """``c I`` for a multiple of the identity, else an aligned matrix on its own lines."""
    c = _scalar_identity(X) if X.shape[0] == X.shape[1] else None
    if c is not None:
        return "0" if c == 0 else f"{_g(c)} I"
    cells = [[_g(v) for v in row] for row in X]
    width = max(len(s) for row in cells for s in row)
    pad = " " * indent
    lines = ["[" + "  ".join(s.rjust(width) for s in row) + "]" for row in cells]
    return "\n" + "\n".join(pad + line for line in lines)


def _grouped(values, fmt) -> str:
    """Distinct values with multiplicities: '0.585 (×6), 6.41548 (×6)'."""
    groups: list[list] = []
    for v in values:
        for grp in groups:
            if abs(v - grp[0]) <= 1e-9 * max(1.0, abs(v)):
                grp[1] += 1
                break
        else:
            groups.append([v, 1])
    return ", ".join(fmt(v) + (f" (×{k})" if k > 1 else "") for v, k in groups)


def _poles(poles) -> str:
    # show conjugate pairs once, as a ± b j
    shown = [p for p in poles if p.imag >= -1e-12 * max(1.0, abs(p))]

    def fmt(p):
        if abs(p.imag) <= 1e-12 * max(1.0, abs(p)):
            return _g(p.real)
        return f"{_g(p.real)} ± {_g(abs(p.imag))}j"

    return _grouped(shown, fmt) if len(shown) else "none"


def _certificate_lines(design: Design, sampled=None) -> list[str]:
    cert = design.certificate
    rows = []
    checks = cert.checks + (() if sampled is None else (sampled_data_check(sampled.margin),))
    for c in checks:
        rows.append((c.description, f"{c.value:.6g}", f"{c.relation} {c.threshold:.3g}", "ok" if c.passed else "FAIL"))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    w2 = max(len(r[2]) for r in rows)
    lines = ["certificate"]
    for d, v, t, s in rows:
        lines.append(f"  {d.ljust(w0)}  {v.rjust(w1)}  {t.ljust(w2)}  {s}")
    storage = "P22" if design.law == "pid" else "Y"
    lines.append(
        f"  eigenvalues of the storage matrix {storage} of V (eq. 14): {_grouped(sorted(cert.storage_eigenvalues), _g)}"
    )
    filt = "[[-T2/ρ, -T3/ρ], [I, 0]]" if design.law == "pid" else "-T2/ρ"
    lines.append(f"  error-filter poles ({filt}): {_poles(cert.filter_poles)}")
    lines.append(f"  γ·ρ = {_g(cert.gamma_rho)}  (L2 gain bound from the torque disturbance d_τ to z, since d = ρ d_τ)")
    if sampled is not None:
        lines.extend("  " + line for line in sampled.describe())
    passed = cert.passed and (sampled is None or sampled.stable)
    lines.append(
        "result: "
        + ("CERTIFIED" if passed else "REFUSED")
        + ("" if sampled is None or sampled.stable else " (unstable sampled; generated only with --allow-unstable)")
    )
    return lines


def format_design(design: Design, robot_name: str, sampled=None) -> str:
    """The whole report: weights, γ and ρ, T, the storage, the gains, the certificate (with the
    sampled-data check ``sampled``, a ``sampling.SampledCheck``, if given)."""
    n = design.n
    law = (
        "PID law (paper sections 3-4)"
        if design.law == "pid"
        else "PD law (Feng-Postlethwaite predecessor, docs/theory.md §7)"
    )
    out = [f"hinfgen gains: {robot_name} (n = {n}), {law}, {design.case} case"]
    w = design.weights
    if design.case == "particular":
        if design.law == "pid":
            out.append(
                f"weights   Q1 = w1² I, Q2 = w2² I, Q3 = w3² I, R = wu² I, no cross terms "
                f"(w1 = {_g(w['w1'])}, w2 = {_g(w['w2'])}, w3 = {_g(w['w3'])}, wu = {_g(w['wu'])})"
            )
        else:
            out.append(
                f"weights   Q1 = w1² I, Q2 = w2² I, R = wu² I (w1 = {_g(w['w1'])}, "
                f"w2 = {_g(w['w2'])}, wu = {_g(w['wu'])})"
            )
    else:
        q_eig = np.linalg.eigvalsh(design.Q)
        r_eig = np.linalg.eigvalsh(design.R)
        out.append(
            f"weights   Q {3 * n}×{3 * n} (eigenvalues {_g(q_eig.min())} … {_g(q_eig.max())}), "
            f"R {n}×{n} ({_g(r_eig.min())} … {_g(r_eig.max())}), C̄ {3 * n}×{n} "
            f"({'zero' if not np.any(design.Cbar) else 'max |entry| ' + _g(np.max(np.abs(design.Cbar)))})"
        )
    gamma_line = f"γ         {_g(design.gamma)}"
    if design.gamma_note:
        gamma_line += f"   ({design.gamma_note})"
    out.append(gamma_line)
    rho_line = f"ρ         {_g(design.rho)}   (T1 = ρI; γ·ρ = {_g(design.gamma_rho)})"
    out.append(rho_line)
    if design.rho_rule == "inflated":
        dq = design.Q_solved[:n, :n] - design.Q[:n, :n]
        out.append(
            f"          ρ by the inflation rule (docs/theory.md §2(c)): the smallest ρ with Q1'(ρ) ≥ Q1; "
            f"(15) solved for Q' = Q + diag(Q1' − Q1, 0, 0), max|Q1' − Q1| = {_g(np.max(np.abs(dq)))}"
        )
    elif design.rho_rule == "exact":
        out.append(
            "          ρ from the (1,1) block of eq. (15), which the weights satisfy exactly (docs/theory.md §2)"
        )
    if design.gamma_search and design.gamma_search.get("objective") == "gamma_rho":
        gs = design.gamma_search
        out.append(
            f"γ search  the γ minimising γ·ρ_min(γ) (the bound from d_τ to z; ρ by the inflation rule): "
            f"golden section on a grid over (√λmax(R), …) = ({_g(gs['bound'])}, …)"
        )
        out.append(
            f"          γ ∈ [{_g(gs['lower'])}, {_g(gs['upper'])}] (γ·ρ = {_g(gs['gamma_rho_lower'])}, "
            f"{_g(gs['gamma_rho_upper'])} at the ends), tolerance {_g(gs['tol'])}, "
            f"{gs['grid_points']} grid points, {gs['iterations']} steps"
        )
    elif design.gamma_search:
        gs = design.gamma_search
        out.append(
            f"γ search  smallest certified γ by bisection on (√λmax(R), γ_hi] = "
            f"({_g(gs['bound'])}, …]: γ ∈ ({_g(gs['lower'])}, {_g(gs['upper'])}], tolerance "
            f"{_g(gs['tol'])}, {gs['iterations']} steps"
        )
        out.append("          (as γ → √λmax(R), ρ grows without bound: γ·ρ, not γ, is the physical figure)")
    out.append("")

    if design.case == "particular":
        a, r = design.a, design.r
        if design.law == "pid":
            b = design.b
            out.append(f"scalars   a = √(w2² + 2 w1 w3)/w1 = {_g(a)}")
            out.append(f"          b = w3/w1 = {_g(b)}")
            out.append(f"          r = 1/wu² = {_g(r)}")
        else:
            out.append(f"scalars   w2/w1 = {_g(a)}, r = 1/wu² = {_g(r)}")
    indent = 14
    out.append(f"T         T1 = ρI = {_mat(design.T1, indent)}")
    out.append(f"          T2 = {_mat(design.T2, indent)}")
    if design.law == "pid":
        out.append(f"          T3 = {_mat(design.T3, indent)}")
        out.append(f"storage   Y  = {_mat(design.Y, indent)}")
        out.append(f"          S  = {_mat(design.S, indent)}")
        out.append(f"          Z  = {_mat(design.Z, indent)}")
        out.append(f"          Z + 2S = {_mat(design.Zp, indent + 4)}")
        out.append(
            "          (P22 = [[Y, S], [Sᵀ, Z + 2S]]; Z = (Z + 2S) − 2S is not symmetric when S is not, "
            "docs/theory.md §2)"
            if not np.allclose(design.S, design.S.T)
            else "          (P22 = [[Y, S], [S, Z + 2S]], docs/theory.md §0)"
        )
    else:
        out.append(f"storage   Y  = {_mat(design.Y, indent)}")
    out.append("")

    out.append("gains     (paper section 4; C = Ṁ/2 + N, the Christoffel factorisation)")
    if design.case == "particular" and design.law == "pid":
        a, b, r = design.a, design.b, design.r
        out.append(f"          K_D = a M + C + r I      = {_g(a)} M + C + {_g(r)} I")
        out.append(f"          K_P = b M + a (C + r I)  = {_g(b)} M + {_g(a)} C + {_g(a * r)} I")
        out.append(f"          K_I = b (C + r I)        = {_g(b)} C + {_g(b * r)} I")
        out.append("          independent of γ (paper section 4)")
    elif design.law == "pd":
        a, r = design.a, design.r
        out.append(f"          K_D = (w2/w1) M + C + r I  = {_g(a)} M + C + {_g(r)} I")
        out.append(f"          K_P = (w2/w1) (C + r I)    = {_g(a)} C + {_g(a * r)} I")
        out.append("          K_I = 0")
    else:
        out.append("          K_D = M a2 + C + ku_D")
        out.append("          K_P = M a3 + C a2 + ku_P")
        out.append("          K_I = C a3 + ku_I")
        out.append("          with a2 = T2/ρ, a3 = T3/ρ, [ku_D ku_P ku_I] = R⁻¹(C̄ᵀ + T)/ρ:")
    out.append("control   τ = M (q̈_r − a2 ė − a3 e) + C (q̇_r − a2 e − a3 ∫e) + G − ku x,  x = [ė; e; ∫e]")
    out.append(f"          a2 = {_mat(design.a2, indent + 5)}")
    out.append(f"          a3 = {_mat(design.a3, indent + 5)}")
    blocks = [design.ku[:, k * n : (k + 1) * n] for k in range(3)]
    scal = [_scalar_identity(B) for B in blocks]
    if all(s is not None for s in scal) and scal[0]:
        r0 = scal[0]
        parts = ["I"] + [("0" if s == 0 else f"{_g(s / r0)} I") for s in scal[1:]]
        out.append(f"          ku = {_g(r0)} [{', '.join(parts)}]")
    else:
        for name, B in zip(("ku_D", "ku_P", "ku_I"), blocks):
            out.append(f"          {name} = {_mat(B, indent + 7)}")
    if design.solver:
        s = design.solver
        out.append(
            f"          (symmetry conditions: {s['roots_found']} distinct roots found from "
            f"{s['solves']} starts over O(n)×O(n); {s['admissible_roots']} with V > 0 and a "
            f"Hurwitz filter)"
        )
    out.append("")
    out.extend(_certificate_lines(design, sampled))
    return "\n".join(line.rstrip() for line in "\n".join(out).splitlines()) + "\n"
