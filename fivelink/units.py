"""Units. Files and printed tables use the paper's units (mm, N, N·mm, deg, cm^2);
everything inside fivelink is SI (m, N, N·m, rad, m^2). Conversions happen once, in ``io``
on the way in and in the report code on the way out.
"""

import math

MM = 1e-3  #: 1 mm in m
N_MM = 1e-3  #: 1 N·mm in N·m
CM2 = 1e-4  #: 1 cm^2 in m^2
DEG = math.pi / 180.0  #: 1 deg in rad
N_PER_CM2 = 1e4  #: 1 N/cm^2 in Pa
