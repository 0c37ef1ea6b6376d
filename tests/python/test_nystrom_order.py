"""The order conditions of the two Runge-Kutta-Nystrom pairs, RKN32 (4 stages, FSAL, stages 2 and 3
at one position) and KN32 (Kutta's third-order method in Nystrom form, 3 stages, its third stage at the
new position), checked symbolically with sympy on the coefficients as they are written in
fmu-core/src/ode/tableau.rs (parsed from the source, so that the shipped tableaux are what is checked,
independently of the Rust tests that measure the order).

The test system is a general autonomous mechanical system q'' = f(q, v), v = q', with a first-order
integral w' = g(q, v) beside it (like the models' W_in and W_diss). f and g are generic polynomials of
degree 3 in (q, v) with symbolic coefficients: every derivative up to third order that the Taylor
expansion of a step to h^3 can involve is then an independent symbol, so agreement of the Taylor
coefficients is agreement for every smooth f and g.

Run from the repository root:  python -m pytest tests/python/test_nystrom_order.py
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import sympy as sp

REPO = Path(__file__).resolve().parent.parent.parent
ODE_RS = REPO / "fmu-core" / "src" / "ode" / "tableau.rs"

h, v0 = sp.symbols("h v0")
ORDER = 4  # every expansion is truncated above h^4


def _rows(block: str, field: str) -> list[list[sp.Rational]]:
    """The rows of `field: [...]` in `block` as exact rationals ("2.0 / 3.0" -> 2/3; "[0.0; 7]" ->
    seven zeros)."""
    m = re.search(rf"\b{field}: \[", block)
    assert m, f"no field {field} in the tableau"
    i, depth = m.end() - 1, 0
    for j in range(i, len(block)):
        depth += {"[": 1, "]": -1}.get(block[j], 0)
        if depth == 0:
            body = block[i + 1:j]
            break
    body = re.sub(r"\[0\.0; 7\]", "[" + ", ".join(["0.0"] * 7) + "]", body)
    rows = re.findall(r"\[([^\[\]]*)\]", body) or [body]

    def num(text: str) -> sp.Rational:
        return sp.nsimplify(sp.sympify(re.sub(r"(\d+)\.0\b", r"\1", text.strip())), rational=True)

    return [[num(x) for x in r.split(",") if x.strip()] for r in rows]


# name of the constant in ode/tableau.rs -> (stages, FSAL)
PAIRS = {"RKN32": (4, True), "KN32": (3, False)}


def load_tableau(name: str) -> dict:
    """The tableau `{name}_TAB` of ode/tableau.rs as exact rationals, with its stage count and FSAL flag
    checked against PAIRS."""
    src = ODE_RS.read_text()
    start = src.index(f"const {name}_TAB: Tableau = Tableau {{")
    block = src[start:src.index("\n};", start)]
    stages, fsal = PAIRS[name]
    t = {
        "name": name,
        "n": stages,
        "a": _rows(block, "a"),
        "b": _rows(block, "b")[0],
        "e": _rows(block, "e")[0],
        "c": _rows(block, "c")[0],
        "abar": _rows(block, "abar"),
        "bbar": _rows(block, "bbar")[0],
    }
    assert f"fsal: {'true' if fsal else 'false'}" in block and f"stages: {stages}" in block
    return t


@pytest.fixture(scope="module", params=sorted(PAIRS))
def tableau(request):
    """Each pair in turn, for the checks that apply to both."""
    return load_tableau(request.param)


@pytest.fixture(scope="module")
def rkn32():
    return load_tableau("RKN32")


@pytest.fixture(scope="module")
def kn32():
    return load_tableau("KN32")


class S:
    """A power series in h truncated above h^ORDER: its coefficients, each a polynomial in the
    symbols of f, g and v0, kept expanded."""

    def __init__(self, c):
        c = list(c)[:ORDER + 1]
        self.c = [sp.expand(x) for x in c + [sp.Integer(0)] * (ORDER + 1 - len(c))]

    @staticmethod
    def const(x):
        return S([x])

    def __add__(self, o):
        o = o if isinstance(o, S) else S.const(o)
        return S([x + y for x, y in zip(self.c, o.c)])

    __radd__ = __add__

    def __mul__(self, o):
        if not isinstance(o, S):
            return S([x * o for x in self.c])
        return S([sum(self.c[i] * o.c[k - i] for i in range(k + 1)) for k in range(ORDER + 1)])

    __rmul__ = __mul__

    def shift(self, k: int, scale=1):
        """self · scale · h^k."""
        return S([sp.Integer(0)] * k + [x * scale for x in self.c])

    def integral(self):
        """∫_0^h self dt (self a function of t, written in h)."""
        return S([sp.Integer(0)] + [x / (k + 1) for k, x in enumerate(self.c)])


def _taylor(name: str):
    """u(q0 + dq, v0 + dv) for an unknown smooth u, to third order in (dq, dv): its partial
    derivatives at (q0, v0) are the symbols {name}_ij. dq and dv are O(h), so the terms dropped
    are O(h^4) and do not reach the coefficients of h^0..h^3 compared below."""
    d = {(i, j): sp.Symbol(f"{name}_{i}{j}") for i in range(4) for j in range(4 - i)}

    def u(dq: S, dv: S) -> S:
        out = S([])
        pq = [S.const(1)]
        pv = [S.const(1)]
        for _ in range(3):
            pq.append(pq[-1] * dq)
            pv.append(pv[-1] * dv)
        for (i, j), c in d.items():
            out = out + pq[i] * pv[j] * (c / (sp.factorial(i) * sp.factorial(j)))
        return out
    return u


f = _taylor("f")  # the acceleration a(q, v)
g = _taylor("g")  # the integrand of the first-order state w
V0H = S([0, v0])  # v0 h


def _exact():
    """The exact dq(h), dv(h), dw(h) of q'' = f, w' = g from (q0, v0), to h^ORDER, by Picard
    iteration on the truncated expansions (each pass fixes one more power of h)."""
    dq, dv = V0H, S([])
    for _ in range(ORDER + 1):
        acc = f(dq, dv)
        dq, dv = V0H + acc.integral().integral(), acc.integral()
    dw = g(dq, dv).integral()
    return dq.c, dv.c, dw.c


@pytest.fixture(scope="module")
def step(tableau):
    """One step of the pair from (q0, v0, w0) as increments dq, dv, dw, the stage accelerations,
    the embedded velocity increment and the positions' error estimate, to h^ORDER."""
    a, c, abar = tableau["a"], tableau["c"], tableau["abar"]
    n = tableau["n"]
    acc, pw, vel = [], [], []
    for i in range(n):
        dqi = V0H * c[i] + sum((acc[j] * abar[i][j] for j in range(i)), S([])).shift(2)
        dvi = sum((acc[j] * a[i][j] for j in range(i)), S([])).shift(1)
        vel.append(dvi + v0)
        acc.append(f(dqi, dvi))
        pw.append(g(dqi, dvi))
    bbar, b, e = tableau["bbar"], tableau["b"], tableau["e"]

    def comb(xs, w, k):
        return sum((x * wj for x, wj in zip(xs, w)), S([])).shift(k)

    return dict(
        dq1=(V0H + comb(acc, bbar, 2)).c,
        dv1=comb(acc, b, 1).c,
        dw1=comb(pw, b, 1).c,
        # The embedded solution has the weights b - e; the positions' estimate is built from the
        # stage velocities, as the stepper does.
        dv_hat=comb(acc, [bj - ej for bj, ej in zip(b, e)], 1).c,
        q_err=comb(vel, e, 1).c,
    )


@pytest.fixture(scope="module")
def exact():
    return _exact()


def test_rkn32_fsal_stage_is_the_new_state(rkn32):
    # Stage 4 sits at (q1, v1): the next step's first stage is this step's last.
    assert rkn32["c"][3] == 1
    assert rkn32["abar"][3][:3] == rkn32["bbar"][:3] and rkn32["a"][3][:3] == rkn32["b"][:3]
    assert rkn32["b"][3] == 0 and rkn32["bbar"][3] == 0


def test_rkn32_stages_two_and_three_share_their_position(rkn32):
    assert rkn32["c"][1] == rkn32["c"][2]
    assert rkn32["abar"][1][:2] == rkn32["abar"][2][:2] and rkn32["abar"][2][1] == 0


def test_kn32_third_stage_is_at_the_new_position(kn32):
    # Stage 3 sits at q1 (with other velocities), so the next step's first stage reuses its
    # position part; the new position does not use stage 3 (it is computed before it).
    assert kn32["c"][2] == 1
    assert kn32["abar"][2][:2] == kn32["bbar"][:2] and kn32["bbar"][2] == 0
    assert kn32["a"][2][:2] != kn32["b"][:2]


def test_the_estimate_has_bogacki_shampines_leading_coefficient(tableau):
    # For a quadrature v' = f(t) the estimate is h^3 f''/2 sum_j e_j c_j^2 + O(h^4); both pairs
    # take Bogacki-Shampine 3(2)'s magnitude, 1/48.
    e, c = tableau["e"], tableau["c"]
    assert sum(e) == 0 and sum(ej * cj for ej, cj in zip(e, c)) == 0
    assert abs(sum(ej * cj ** 2 for ej, cj in zip(e, c)) / 2) == sp.Rational(1, 48)


def test_the_step_is_third_order_in_positions_velocities_and_integrals(step, exact):
    eq, ev, ew = exact
    got_q, got_v, got_w = (step[k] for k in ("dq1", "dv1", "dw1"))
    for k in range(4):  # local error O(h^4): the coefficients of h^0..h^3 agree
        assert sp.expand(got_q[k] - eq[k]) == 0, f"q: h^{k}: {sp.factor(got_q[k] - eq[k])}"
        assert sp.expand(got_v[k] - ev[k]) == 0, f"v: h^{k}: {sp.factor(got_v[k] - ev[k])}"
        assert sp.expand(got_w[k] - ew[k]) == 0, f"w: h^{k}: {sp.factor(got_w[k] - ew[k])}"
    # ... and not fourth order: the h^4 coefficient of v differs for a generic system.
    assert sp.expand(got_v[4] - ev[4]) != 0


def test_the_error_estimate_is_of_second_order(step, exact):
    ev = exact[1]
    hat = step["dv_hat"]
    for k in range(3):
        assert sp.expand(hat[k] - ev[k]) == 0, f"embedded v: h^{k}"
    assert sp.expand(hat[3] - ev[3]) != 0, "the embedded solution must not be third order"
    # The positions' estimate h sum_j e_j v_j is O(h^3) too, and not identically zero.
    qe = step["q_err"]
    assert qe[:3] == [0, 0, 0] and qe[3] != 0
