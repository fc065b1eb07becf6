"""Unit conversions and physical constants, in one place.

Inside the plant the tables' units are kept (ft, slug, lbf, deg); these constants
convert at the boundaries.
"""

import math

__all__ = [
    "DEG2RAD", "RAD2DEG", "FT2M", "M2FT", "SLUG2KG", "KG2SLUG", "LBF2N", "N2LBF",
    "G_DYNAMICS_FPS2", "G_LOAD_FACTOR_FPS2",
]

#: pi as the reference model defines it, ``arccos(-1)``.
PI = math.acos(-1.0)
DEG2RAD = PI / 180.0
RAD2DEG = 180.0 / PI

FT2M = 0.3048
M2FT = 1.0 / FT2M
SLUG2KG = 14.593902937206364
KG2SLUG = 1.0 / SLUG2KG
LBF2N = 4.4482216152605
N2LBF = 1.0 / LBF2N

#: Gravity used in the equations of motion of the reference model (ft/s^2).
G_DYNAMICS_FPS2 = 32.17
#: Gravity used only for the Nx, Ny, Nz outputs of the reference model (ft/s^2).
G_LOAD_FACTOR_FPS2 = 32.174
