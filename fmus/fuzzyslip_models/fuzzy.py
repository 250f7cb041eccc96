"""Adaptive fuzzy velocity controller (paper eq. 12-15 and 19-35; spec controllers.md, 3).

Control law (eq. 27): ``Q = Gamma_hat^T P(x) + K s - delta`` with ``s = u_d - u_R``,
adaptation (eq. 34) ``Gamma_hat += h P(x) s^T diag(gamma_v, gamma_omega)`` by forward
Euler at every control step, robust term (eq. 35) with a boundary layer
``-delta = diag(rho) s / max(||s||, eps_delta)`` (``rho = eps_M + Z`` per output).
``Q`` is ``[tau_left, tau_right]`` directly (``paper`` mapping) or the generalised forces
``J^T tau = [F_traction, M_yaw]`` (``consistent``), with gains in those units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product

import numpy as np

from .component import require

MAPPINGS = ("paper", "consistent")


@dataclass(frozen=True)
class MembershipGrid:
    """Gaussian memberships per input and the full rule grid (product inference).

    Attributes
    ----------
    centres, widths : tuple of tuple of float
        Per input dimension, the centres c and widths sigma of
        ``A(x; c, sigma) = exp(-(x - c)^2 / sigma^2)`` (eq. 15).
    """

    centres: tuple
    widths: tuple

    @property
    def rule_count(self) -> int:
        return math.prod(len(c) for c in self.centres)

    def basis(self, x) -> np.ndarray:
        """Normalised fuzzy basis functions p_j(x) (eq. 13), rules in row-major grid order.

        Computed in the log domain so that inputs far outside every membership still give
        a well-defined partition of unity instead of 0/0. Plain floats: a grid has a few dozen
        rules at most, where numpy's per-call cost was most of the controller's time.
        """
        exponents = [0.0]
        for xi, c, w in zip(x, self.centres, self.widths):
            memberships = [-(((xi - cj) / wj) ** 2) for cj, wj in zip(c, w)]
            exponents = [a + b for a in exponents for b in memberships]
        top = max(exponents)
        weights = [math.exp(e - top) for e in exponents]
        total = 0.0
        for weight in weights:
            total += weight
        return np.array([weight / total for weight in weights])

    def rule_centres(self) -> list[tuple]:
        return list(product(*self.centres))


def consistent_gains(k_p_v: float, k_p_omega: float, wheel_radius: float, track_width: float):
    """Consistent-mapping gains equivalent to the paper mapping's ``diag(k_p_v, k_p_omega)``.

    In the paper mapping ``tau = K_p s``, so the generalised force is ``Q = J^T K_p s`` with
    ``J^T = [[1/r, 1/r], [-W/(2r), W/(2r)]]``: a full matrix, whose off-diagonal terms spread
    the yaw-moment demand over both error channels. A diagonal ``K_Q`` cannot copy it; the
    rule (docs/model.md) keeps what matters for the loop's feel on the decoupled mass matrix
    ``M_bar = J^T M_theta J``: the traction gain on ``s_v`` (``k_p_v / r``, the same
    torque-sum response) and the determinant, i.e. the product of the two closed-loop
    eigenvalues ``det(M_bar^-1 K)``: ``det(J^T K_p) = k_p_v k_p_omega W / r^2``. That gives
    the yaw gain ``k_p_omega W / r``. Returns ``(k_q_v [N s/m], k_q_omega [N m s/rad])``;
    applied to the robust term's magnitudes it gives ``(rho / r [N], rho W / r [N m])``.
    """
    return k_p_v / wheel_radius, k_p_omega * track_width / wheel_radius


def generalised_to_torque(q1: float, q2: float, mapping: str, wheel_radius: float, track_width: float):
    """Map the controller's 2-vector to (tau_left, tau_right) [N m]."""
    if mapping == "paper":
        return q1, q2
    r = wheel_radius
    return r * (q1 / 2.0 - q2 / track_width), r * (q1 / 2.0 + q2 / track_width)


@dataclass(frozen=True)
class FuzzyLawParams:
    """Numerical parameters of the control law (see module docstring for the symbols)."""

    gains: tuple  # diagonal of K, in the units of the chosen mapping
    rates: tuple  # (gamma_v, gamma_omega)
    robust_gains: tuple  # eps_M + Z per output, in the units of the chosen mapping
    boundary_layer: float  # eps_delta
    compensation: bool
    robust: bool
    mapping: str
    wheel_radius: float
    track_width: float
    grid: MembershipGrid

    def __post_init__(self):
        require(self.mapping in MAPPINGS, "torque_mapping", self.mapping, f"must be one of {', '.join(MAPPINGS)}")
        require(self.boundary_layer > 0.0, "boundary_layer", self.boundary_layer, "must be > 0")
        for name, gain in zip(
            ("robust_gain", "robust_gain") if self.mapping == "paper" else ("robust_gain_q_v", "robust_gain_q_omega"),
            self.robust_gains,
        ):
            require(gain >= 0.0, name, gain, "must be >= 0")


@dataclass
class LawOutput:
    """One evaluation of the law: torques and their parts, all (left, right) [N m]."""

    tau: tuple
    fuzzy: tuple
    proportional: tuple
    robust: tuple
    s: tuple


class AdaptiveFuzzyLaw:
    """Controller state ``Gamma_hat`` (N x 2) and the law. ``Gamma_hat(0) = 0``."""

    def __init__(self, params: FuzzyLawParams):
        self.params = params
        self.gamma_hat = np.zeros((params.grid.rule_count, 2))

    def evaluate(self, u_d, u_r, x) -> tuple[LawOutput, np.ndarray]:
        """Torques for command ``u_d``, measurement ``u_r`` and premise ``x``; returns the FBFs too."""
        p = self.params
        s = (u_d[0] - u_r[0], u_d[1] - u_r[1])
        basis = p.grid.basis(x)
        if p.compensation:
            fuzzy = self.gamma_hat.T @ basis
            fuzzy = (float(fuzzy[0]), float(fuzzy[1]))
        else:
            fuzzy = (0.0, 0.0)
        prop = (p.gains[0] * s[0], p.gains[1] * s[1])
        if p.robust:
            scale = 1.0 / max(math.hypot(*s), p.boundary_layer)
            robust = (p.robust_gains[0] * scale * s[0], p.robust_gains[1] * scale * s[1])
        else:
            robust = (0.0, 0.0)

        def to_torque(q):
            return generalised_to_torque(q[0], q[1], p.mapping, p.wheel_radius, p.track_width)

        parts = [to_torque(q) for q in (fuzzy, prop, robust)]
        tau = tuple(parts[0][i] + parts[1][i] + parts[2][i] for i in range(2))
        return LawOutput(tau, parts[0], parts[1], parts[2], s), basis

    def adapt(self, basis: np.ndarray, s, h: float) -> None:
        """Eq. 34 by forward Euler over one control period ``h`` (only with compensation on)."""
        if self.params.compensation:
            rates = self.params.rates
            self.gamma_hat += h * np.outer(basis, (rates[0] * s[0], rates[1] * s[1]))


def fuzzy_params_check(name: str, centres: tuple, widths: tuple) -> None:
    """Memberships of one input: as many widths as centres, widths > 0."""
    require(
        len(centres) == len(widths),
        f"widths_{name}",
        widths,
        f"needs one width per centre ({len(centres)} centres in centres_{name})",
    )
    require(all(w > 0.0 for w in widths), f"widths_{name}", widths, "every width must be > 0")
