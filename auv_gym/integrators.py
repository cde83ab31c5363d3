"""The integrators of docs/model.md (the thesis' Chapter 8), one registry by name.

Explicit methods are one table ``T`` (S+1, 1+n, S) for the single commutator-free kernel in
:mod:`auv_gym.dynamics`: ``T[i, 0]`` are the vector-state coefficients of stage i (row S: the
weights b), ``T[i, 1:]`` the coefficients of the exponentials composing its attitude (applied left to
right, first exponential first; unused ones are zero). ``c`` are the stage times as fractions of h.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Integrator:
    """A named one-step method.

    Attributes:
        name: registry name.
        order: the global order of accuracy (checked by the test-suite).
        description: one line for users.
        kind: ``"cf"`` (explicit commutator-free / Crouch-Grossman / RK tables) or ``"lgvi"``.
        lie: attitude advanced by exponentials (stays on SO(3)); ``False`` for plain RK4 on R.
        attitude_only: the method only integrates the attitude-only plant (Chapter 4).
        thesis_variant: for LGVI, the thesis' update (8.9)-(8.11) instead of Lee-Leok-McClamroch's.
    """

    name: str
    order: int
    description: str
    kind: str = "cf"
    lie: bool = True
    attitude_only: bool = False
    thesis_variant: bool = False
    T: np.ndarray | None = None
    c: np.ndarray | None = None

    def __setstate__(self, state: dict) -> None:
        # A copy or unpickling restores T writable; the kernels compile one specialisation per
        # writeable flag, so it is read-only again, as the registry's (no recompile for a copied env).
        self.__dict__.update(state)
        if self.T is not None:
            self.T.flags.writeable = False

    @property
    def stages(self) -> int:
        """Number of stages (vector-field evaluations) per step."""
        return 2 if self.kind == "lgvi" else self.T.shape[2]


def _table(A, exps):
    """Pack the vector coefficients ``A`` (S+1 rows) and per-row exponential lists into T, c."""
    A = np.asarray(A, dtype=np.float64)
    S = A.shape[1]
    T = np.zeros((S + 1, 1 + max(len(e) for e in exps), S))
    T[:, 0] = A
    for i, row in enumerate(exps):
        for e, coeffs in enumerate(row):
            T[i, 1 + e] = coeffs
        # Consistency: the exponentials of a row must add up to its vector coefficients.
        assert len(row) == 0 or np.allclose(np.sum(row, axis=0), A[i], atol=1e-15), i
    T.flags.writeable = False
    return T, A[:S].sum(axis=1)


def crouch_grossman(name, a, b, order, description):
    """A Crouch-Grossman method: stage i = R0 exp(h a_i1 K_1) ... exp(h a_i,i-1 K_i-1)."""
    S = len(b)
    A = np.zeros((S + 1, S))
    for i, row in enumerate(a, start=1):
        A[i, : len(row)] = row
    A[S] = b
    exps = []
    for i in range(S + 1):
        row = []
        for j in range(S):
            if A[i, j] != 0.0:
                coeffs = np.zeros(S)
                coeffs[j] = A[i, j]
                row.append(coeffs)
        exps.append(row)
    T, c = _table(A, exps)
    return Integrator(name, order, description, T=T, c=c)


_RK4_A = [[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0], [1 / 6, 1 / 3, 1 / 3, 1 / 6]]


def _rkcg4():
    exps = [
        [],
        [[0.5, 0, 0, 0]],
        [[0, 0.5, 0, 0]],
        [[0.5, 0, 0, 0], [-0.5, 0, 1, 0]],  # R4 = R2 exp(F3 - F1/2)
        # E = (3F1 + 2F2 + 2F3 - F4)/12 applied first, then L: reversing them drops the order to 2.
        [np.array([3, 2, 2, -1]) / 12, np.array([-1, 2, 2, 3]) / 12],
    ]
    T, c = _table(_RK4_A, exps)
    return Integrator(
        "rkcg4",
        4,
        "commutator-free Lie group RK4 (Celledoni-Marthinsen-Owren 2003); classical RK4 on vectors",
        T=T,
        c=c,
    )


def _rk4():
    T, c = _table(_RK4_A, [[]] * 5)
    return Integrator(
        "rk4",
        4,
        "classical RK4 on the nine entries of R, no projection (drifts off SO(3))",
        lie=False,
        T=T,
        c=c,
    )


INTEGRATORS: dict[str, Integrator] = {
    m.name: m
    for m in (
        _rkcg4(),
        crouch_grossman(
            "cg3",
            [[3 / 4], [119 / 216, 17 / 108]],
            [13 / 51, -2 / 3, 24 / 17],
            3,
            "Crouch-Grossman 1993, 3 stages",
        ),
        crouch_grossman(
            "cg4",
            [
                [0.8177227988124852],
                [0.3199876375476427, 0.0659864263556022],
                [0.9214417194464946, 0.4997857776773573, -1.0969984448371582],
                [0.3552358559023322, 0.2390958372307326, 1.3918565724203246, -1.1092979392113465],
            ],
            [0.1370831520630755, -0.0183698531564020, 0.7397813985370780, -0.1907142565505889, 0.3322195591068374],
            4,
            "Crouch-Grossman order 4, 5 stages (Jackiewicz-Marthinsen-Owren 2000, Example 1)",
        ),
        Integrator(
            "lgvi",
            2,
            "Lie group variational integrator (Lee-Leok-McClamroch), attitude-only plant",
            kind="lgvi",
            attitude_only=True,
        ),
        Integrator(
            "lgvi-thesis",
            1,
            "the thesis' LGVI update (8.9)-(8.11), first order, attitude-only plant",
            kind="lgvi",
            attitude_only=True,
            thesis_variant=True,
        ),
        _rk4(),
    )
}
"""Integrators by name; ``rkcg4`` is the default."""

DEFAULT_INTEGRATOR = "rkcg4"


def get_integrator(name: str) -> Integrator:
    """The integrator registered as ``name``; ``ValueError`` listing the choices otherwise."""
    try:
        return INTEGRATORS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown integrator {name!r}; choose one of {sorted(INTEGRATORS)}") from None
