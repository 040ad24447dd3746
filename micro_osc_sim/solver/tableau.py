"""Coefficients of TR-BDF2 (Bank et al. 1985; Hosea & Shampine 1996) on the nodes 0, γ, 1.

Stage 1 is the trapezoidal rule to t + γh, stage 2 BDF2 to t + h; both share d = γ/2. The
third-order quadrature through the three stage derivatives (weights B1, B2, B3) gives the
error estimate (E = B − A) and the energy balance's quadrature (exact for quadratic powers).
"""

import math

GAMMA = 2.0 - math.sqrt(2.0)
D_COEF = GAMMA / 2.0
# BDF2 stage: y_1 = C1 y_γ − C2 y_0 + d h f_1.
C1 = 1.0 / (GAMMA * (2.0 - GAMMA))
C2 = (1.0 - GAMMA) ** 2 / (GAMMA * (2.0 - GAMMA))
# Weights of TR-BDF2 (A) and of the 3rd-order quadrature on nodes 0, γ, 1 (B); E = B − A.
A12 = 1.0 / (2.0 * (2.0 - GAMMA))
B2 = 1.0 / (6.0 * GAMMA * (1.0 - GAMMA))
B3 = 0.5 - 1.0 / (6.0 * (1.0 - GAMMA))
B1 = 1.0 - B2 - B3
E1, E2, E3 = B1 - A12, B2 - A12, B3 - D_COEF
