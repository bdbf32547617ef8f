"""What the paper claims, and its numbers for when a result file does not say."""

from __future__ import annotations

import math

#: The paper's figures for the closed loop and the ATS study, for when a file does not say.
PAPER_POSITION_BOUND = 1e-4  # [m] "less than 0.1 mm"
PAPER_ORIENTATION_BOUND = math.radians(0.05)  # [rad] "less than 0.05 degree"
PAPER_ATS_TARGET = (1.5e-5, math.radians(0.005))  # [m], [rad]: 0.015 mm and 0.005 degree
PAPER_ATS = {"fixed": 0.012, "moving": 0.003}  # [m] r_ATS and s_ATS
PAPER_SENSITIVITY = 4.0  # "four times more sensitive" to the platform points
ANCHOR_NAMES = {"fixed": "frame anchors (r_ATS)", "moving": "platform anchors (s_ATS)"}

CLAIMS = {
    "fig4": (
        "with 100 N in every cable the platform, released at rest at the centre, oscillates "
        "along z without damping, like a mass on a spring (eqs. 17-18)."
    ),
    "fig6": (
        "the radial inertial forces of the cables stay below 0.1 % of their tensions while "
        "the platform accelerates at about 0.5 m/s^2, and each attachment point carries about "
        "340 N along its cable."
    ),
    "tracking": (
        "the decentralized joint-space PD keeps the tracking error below 0.1 mm in position "
        "and 0.05 degree in orientation."
    ),
    "fig9": (
        "the tracking error grows with the radius of the allowed tolerance sphere, and grows "
        "faster for the platform's attachment points than for the frame's, most of all "
        "through the orientation about z."
    ),
    "ats": (
        "keeping 0.015 mm and 0.005 degree allows r_ATS = 12 mm at the frame's attachment "
        "points and s_ATS = 3 mm at the platform's: four times more sensitive to the platform."
    ),
    "ida": (
        "the equations of motion 'can be only represented implicitly, and only special "
        "integration routines can be used for their simulations'; 'usual numerical "
        "integration routines such as Runge-Kutta methods, cannot be used'."
    ),
    "mass": (
        "each cable is a slender bar of mass rho L (rho = 0.007 kg/m) whose inertia enters "
        "the platform's dynamics."
    ),
}
