"""Christoffel phase and group velocities (formulation.md §1) for the report's curves and front
checks; the C++ twin is common/src/material.cpp, and test_christoffel.py holds both to the
spec's axis speeds."""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Material:
    rho: float
    C11: float
    C13: float
    C33: float
    C55: float

    @classmethod
    def from_scene(cls, table: dict) -> "Material":
        m = table["material"]
        return cls(m["rho"], m["C11"], m["C13"], m["C33"], m["C55"])


def phase_velocity(m: Material, phi, mode: str):
    n1, n3 = np.cos(phi), np.sin(phi)
    g11 = m.C11 * n1 ** 2 + m.C55 * n3 ** 2
    g33 = m.C55 * n1 ** 2 + m.C33 * n3 ** 2
    g13 = (m.C13 + m.C55) * n1 * n3
    a, b = 0.5 * (g11 + g33), 0.5 * (g11 - g33)
    d = np.sqrt(b ** 2 + g13 ** 2)
    lam = a + d if mode == "qP" else a - d
    return np.sqrt(np.maximum(lam, 0.0) / m.rho)


def group_velocity(m: Material, phi, mode: str, h: float = 1e-6):
    """V = v n + (dv/dphi) t, with dv/dphi by a central difference (plotting accuracy)."""
    v = phase_velocity(m, phi, mode)
    dv = (phase_velocity(m, phi + h, mode) - phase_velocity(m, phi - h, mode)) / (2 * h)
    c, s = np.cos(phi), np.sin(phi)
    return v * c - dv * s, v * s + dv * c


def wave_surface(m: Material, mode: str, n: int = 2048):
    phi = np.linspace(0, 2 * np.pi, n)
    return group_velocity(m, phi, mode)
