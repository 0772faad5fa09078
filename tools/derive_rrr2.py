#!/usr/bin/env python
"""Derive the open-tree dynamics of the 2-RRR manipulator and generate code.

Development-only tool (needs sympy).  It writes
``sdrectl/plants/_rrr2_generated.py``, which the runtime imports; the runtime
never imports sympy.  Run from the repository root::

    python tools/derive_rrr2.py            # regenerate the module
    python tools/derive_rrr2.py --check    # fail if the committed file is stale
    python tools/derive_rrr2.py --report   # print entries and paper comparison

Model (paper Section 4, Fig. 1; verified against Eqs. 57-58 and 59-67)
----------------------------------------------------------------------
Open tree obtained by cutting joint S.  All angles are relative joint angles,
absolute link angles are sums (``θ13 = θ1 + θ3`` ...).

* link 1: from K = (0, 0), angle θ1, length a1, ends at M
* link 3: from M, relative angle θ3, length a3, ends at R
* link 5 (platform): from R, relative angle θ5; S at a5 along θ135,
  centre of mass G at c5 from R, at angle κ from RS (absolute θ135 + κ),
  P at b5 from R, at angle γ from RS
* link 2: from L = (b1, 0), angle θ2, length a2, ends at N
* link 4: from N, relative angle θ4, length a4, ends at S
* point mass m3A (motor + gearbox of joint M) at M, rotating with link 1
  (inertia I3A about its own centre, paper: 0)
* gravity along -y, potential V = g Σ m_i y_i.

Kinetic energy T = Σ ½ m_i |v_i|² + ½ I_i ω_i², so M = ∂²T/∂q̇² is formed as
Σ m_i J_viᵀ J_vi + I_i J_ωiᵀ J_ωi.  The Coriolis matrix is the Christoffel
form ``C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k`` (so
Ṁ − 2C is skew-symmetric).  The gravity vector ∂V/∂q is split into the
columns of the paper's m×n SDC matrix G(q) (Eqs. 76-81): the cos θ1 terms of
row 1 go to column θ1; the rest of row 1 and rows 3 and 5 go to column θ3;
rows 2 and 4 go to column θ2.  The runtime divides column j by θ_j.
"""
import argparse
import os
import sys
import textwrap

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

HERE = os.path.dirname(os.path.abspath(__file__))
TARGET = os.path.join(HERE, os.pardir, "sdrectl", "plants", "_rrr2_generated.py")

# Constant names, in the order of the ``p`` tuple passed to generated code.
CONST_NAMES = ("a1", "a2", "a3", "a4", "a5", "b1", "c5", "kappa",
               "m1", "m2", "m3", "m4", "m5", "m3A",
               "I1zz", "I2zz", "I3zz", "I4zz", "I5zz", "I3zzA", "g")


def symbols():
    q = sp.symbols("th1:6", real=True)
    qd = sp.symbols("dth1:6", real=True)
    c = dict(zip(CONST_NAMES, sp.symbols(" ".join(CONST_NAMES), real=True)))
    return q, qd, c


def e(angle):
    return sp.Matrix([sp.cos(angle), sp.sin(angle)])


def derive():
    """Return a dict of symbolic quantities of the open tree."""
    q, qd, c = symbols()
    t1, t2, t3, t4, t5 = q
    a1, a2, a3, a4, a5 = (c[k] for k in ("a1", "a2", "a3", "a4", "a5"))
    b1, c5, kap = c["b1"], c["c5"], c["kappa"]
    th13, th135, th24 = t1 + t3, t1 + t3 + t5, t2 + t4

    Mpt = a1 * e(t1)
    Rpt = Mpt + a3 * e(th13)
    Lpt = sp.Matrix([b1, 0])
    Npt = Lpt + a2 * e(t2)

    # (mass, inertia, centre of mass, absolute angle) of every body
    bodies = [
        (c["m1"], c["I1zz"], a1 / 2 * e(t1), t1),
        (c["m3"], c["I3zz"], Mpt + a3 / 2 * e(th13), th13),
        (c["m5"], c["I5zz"], Rpt + c5 * e(th135 + kap), th135),
        (c["m3A"], c["I3zzA"], Mpt, t1),
        (c["m2"], c["I2zz"], Lpt + a2 / 2 * e(t2), t2),
        (c["m4"], c["I4zz"], Npt + a4 / 2 * e(th24), th24),
    ]
    qv = sp.Matrix(q)
    Mm = sp.zeros(5, 5)
    V = 0
    for m, inertia, r, ang in bodies:
        Jv = r.jacobian(qv)
        Jw = sp.Matrix([[sp.diff(ang, qi) for qi in q]])
        Mm += m * Jv.T * Jv + inertia * Jw.T * Jw
        V += m * c["g"] * r[1]
    Mm = Mm.applyfunc(lambda ex: sp.simplify(sp.trigsimp(sp.expand(ex))))
    # Christoffel form of the Coriolis/centrifugal matrix
    Cm = sp.zeros(5, 5)
    for i in range(5):
        for j in range(5):
            Cm[i, j] = sp.simplify(sum(
                sp.Rational(1, 2) * (sp.diff(Mm[i, j], q[k]) + sp.diff(Mm[i, k], q[j])
                                     - sp.diff(Mm[j, k], q[i])) * qd[k]
                for k in range(5)))
    gvec = sp.Matrix([sp.simplify(sp.diff(V, qi)) for qi in q])

    # gravity split into columns (theta1, theta2, theta3) of the SDC G
    g1_c1 = sp.expand(gvec[0]).coeff(sp.cos(t1)) * sp.cos(t1)
    Gs = sp.zeros(5, 3)
    Gs[0, 0] = sp.simplify(g1_c1)
    Gs[0, 2] = sp.simplify(gvec[0] - g1_c1)
    Gs[1, 1] = gvec[1]
    Gs[2, 2] = gvec[2]
    Gs[3, 1] = gvec[3]
    Gs[4, 2] = gvec[4]
    assert sp.simplify(Gs * sp.ones(3, 1) - gvec) == sp.zeros(5, 1)

    # closure (Eqs. 57-58): S reached through both chains
    psi = (Rpt + a5 * e(th135)) - (Npt + a4 * e(th24))
    J = psi.jacobian(qv)
    Jdot = sp.zeros(2, 5)
    for k in range(5):
        Jdot += sp.diff(J, q[k]) * qd[k]
    Jdot = Jdot.applyfunc(sp.simplify)
    return dict(q=q, qd=qd, c=c, M=Mm, C=Cm, gvec=gvec, Gsplit=Gs, V=sp.simplify(V),
                psi=psi, J=J, Jdot=Jdot)


def _code(name, args, exprs, doc):
    """Python source of a function returning ONE flat tuple of floats.

    The matrices in `exprs` are flattened row-major and concatenated; zero
    entries are written as ``0.0`` so that numpy converts the tuple fast.
    A tuple, not a list: numba (``sdrectl.plants._rrr2_numba``) compiles a
    75-float tuple in half the time of a list.
    """
    allx = [x for ex in exprs for x in list(ex)]
    reps, red = sp.cse(allx, symbols=sp.numbered_symbols("x"), optimizations="basic")
    pr = PythonCodePrinter({"fully_qualified_modules": False, "standard": "python3"})
    lines = [f"def {name}({', '.join(args)}):", f'    """{doc}"""']
    for s, ex in reps:
        lines.append(f"    {s} = {pr.doprint(ex)}")
    items = ["0.0" if x == 0 else pr.doprint(x) for x in red]
    body = ",\n        ".join(items)
    lines.append(f"    return (\n        {body},)")
    return "\n".join(lines)


def generate():
    d = derive()
    q, qd = d["q"], d["qd"]
    unpack_p = ", ".join(CONST_NAMES)
    qn = ", ".join(str(s) for s in q)
    qdn = ", ".join(str(s) for s in qd)

    def with_unpack(src, want_qd):
        head, doc, *body = src.split("\n")
        pre = [f"    {qn} = q", f"    ({unpack_p},) = p"]
        if want_qd:
            pre.insert(1, f"    {qdn} = qd")
        return "\n".join([head, doc] + pre + body)

    funcs = [
        with_unpack(_code("dynamics_terms", ["q", "qd", "p"],
                          [d["M"], d["C"], d["Gsplit"], d["Jdot"]],
                          "Flat tuple: M (5x5), C (5x5), gravity split (5x3), Jdot (2x5), row-major."),
                    True),
        with_unpack(_code("closure", ["q", "p"], [d["psi"], d["J"]],
                          "Flat tuple: closure residual psi (2,), then its Jacobian J (2x5) row-major."), False),
        with_unpack(_code("mass_matrix", ["q", "p"], [d["M"]],
                          "Flat tuple: mass matrix M (5x5), row-major."), False),
        with_unpack(_code("gravity_potential", ["q", "p"], [sp.Matrix([d["V"]])],
                          "[V]: gravitational potential energy (J)."), False),
        with_unpack(_code("gravity_vector", ["q", "p"], [d["gvec"]],
                          "Flat tuple: gravity vector dV/dq (5,)."), False),
    ]
    hdr = textwrap.dedent(f'''\
        """Generated by tools/derive_rrr2.py -- DO NOT EDIT.

        Open-tree dynamics of the 2-RRR manipulator derived symbolically (sympy)
        from its Lagrangian; see the generator's docstring for the model.
        Constants tuple ``p`` order: {", ".join(CONST_NAMES)}.
        """
        from math import cos, sin

        CONST_NAMES = {CONST_NAMES!r}

        ''')
    return hdr + "\n\n\n".join(funcs) + "\n"


def report():
    d = derive()
    for name in ("M", "C", "Gsplit", "J", "Jdot"):
        mat = d[name]
        print(f"== {name}")
        for i in range(mat.shape[0]):
            for j in range(mat.shape[1]):
                if mat[i, j] != 0:
                    print(f"  {name}({i + 1},{j + 1}) = {mat[i, j]}")
    print("== V =", d["V"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    if a.report:
        report()
        return 0
    src = generate()
    if a.check:
        with open(TARGET) as fh:
            ok = fh.read() == src
        print("up to date" if ok else "STALE: rerun tools/derive_rrr2.py")
        return 0 if ok else 1
    with open(TARGET, "w") as fh:
        fh.write(src)
    print("wrote", os.path.normpath(TARGET))
    return 0


if __name__ == "__main__":
    sys.exit(main())
