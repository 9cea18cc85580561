"""Numbers printed in Gunzelmann (1982), transcribed from the OCR text, OCR errors corrected.

Only what the thesis prints is here (never a value of ours). Corrections of the OCR
are listed beside each table; a value the OCR lost is absent (``None`` in the items).
"""

from __future__ import annotations

# Appendix A, the sample output of MONSTER (tr = .2, Vs = 5, H = 6): "C(2)= -.1837500000000021E 07" ...
TABLE7_COEFFICIENTS = {"C2": -0.1837500000000021e07, "C3": 0.3675000000000040e08, "C4": -0.2296875000000026e09, "C5": 0.4593750000000055e09}

# Table 7 (Appendix A), every .005 s from 0 to .2 s. OCR corrections: '5-966592' -> 5.966592,
# '-582257' -> .582257, '396687' -> .396687 (disp); '-2662T' -> -26621, '4.5250.' -> 45250.,
# '4.5937.' -> 45937., '59144945250.' -> .591449 / 45250., '^5280.' -> 35280.,
# '?96CS.' -> 29608., '?. 953474' -> 2.953474, '386273' -> .386273, '-15733-' -> -15733.,
# '-3-355435' -> -3.355435, '-71 =562500' -> -71.562500; spaces inside numbers removed.
TABLE7_DISP = (
    6.000000, 6.024910, 6.048645, 6.068558, 6.080904, 6.081327, 6.065278, 6.028355, 5.966592, 5.876674,
    5.756104, 5.603318, 5.417749, 5.199852, 4.951083, 4.673857, 4.371461, 4.047950, 3.708021, 3.356863,
    3.000007, 2.643150, 2.291993, 1.952063, 1.628551, 1.326154, 1.048927, 0.800157, 0.582257, 0.396687,
    0.243900, 0.123330, 0.033410, -0.028354, -0.065277, -0.081327, -0.080904, -0.068559, -0.048646, -0.024911,
    -0.000001,
)
TABLE7_VEL = (
    5.000000, 4.929037, 4.474858, 3.363919, 1.427902, -1.411358, -5.156087, -9.745919, -15.070391, -20.980562,
    -27.299791, -33.833632, -40.378884, -46.731710, -52.695204, -58.085484, -62.737535, -66.509885, -69.288479, -70.989695,
    -71.562500, -70.989738, -69.288564, -66.510011, -62.737697, -58.085676, -52.695421, -46.731946, -40.379073, -33.833829,
    -27.299990, -20.980756, -15.070572, -9.746083, -5.156228, -1.411472, 1.427818, 3.363865, 4.474831, 4.929030,
    5.000000,
)
TABLE7_ACCEL_G = (
    0.000000, -0.107365, -0.386260, -0.778171, -1.232608, -1.706662, -2.164554, -2.577196, -2.921739, -3.181129,
    -3.343665, -3.402547, -3.355435, -3.204003, -2.953486, -2.612244, -2.191311, -1.703951, -1.165210, -0.591472,
    -0.000011, 0.591449, 1.165189, 1.703932, 2.191294, 2.612229, 2.953474, 3.203995, 3.355432, 3.402547,
    3.343668, 3.181136, 2.921748, 2.577209, 2.164569, 1.706678, 1.232625, 0.778186, 0.386273, 0.107373,
    0.000000,
)
TABLE7_JERK = (
    0.0, -15732.0, -26621.0, -33303.0, -36382.0, -36427.0, -33971.0, -29513.0, -23520.0, -16421.0,
    -8613.0, -458.0, 7717.0, 15620.0, 22992.0, 29608.0, 35280.0, 39852.0, 43204.0, 45250.0,
    45937.0, 45250.0, 43204.0, 39852.0, 35280.0, 29608.0, 22992.0, 15620.0, 7718.0, -458.0,
    -8613.0, -16421.0, -23520.0, -29515.0, -33971.0, -36427.0, -36383.0, -33303.0, -26621.0, -15733.0,
    -1.0,
)

# Appendix B: the constants of the cycloidal routine and equations (14)-(18); the text's
# list lost K1's minus sign, the routine's C(1) = -1.0995574E03 has it.
TABLE8_CONSTANTS = {"K1": -1.0995574e03, "K2": 3.14159265e01, "K3": 2.72837045e-02, "K4": 6.0}

# Table 8 (Appendix B). OCR corrections: 'l.OOOOOE-02' -> .01, '3.0OOOOE--02' -> .03 and the
# doubled '--' of the exponents; row times and values split over lines rejoined.
TABLE8_DISP = (
    6.0, 6.02428, 6.04427, 6.05578, 6.05484, 6.03778, 6.00131, 5.94266, 5.85956, 5.75037,
    5.61408, 5.45037, 5.25956, 5.04266, 4.80131, 4.53778, 4.25484, 3.95578, 3.64427, 3.32428,
    3.00000, 2.67572, 2.35573, 2.04422, 1.74516, 1.46222, 1.19869, 0.957343, 0.740443, 0.549632,
    0.385916, 0.249632, 0.140443, 5.73435e-02, -1.31322e-03, -3.77766e-02, -5.48423e-02, -5.57837e-02, -4.42709e-02, -2.42811e-02,
    1.55524e-07,
)
TABLE8_VEL = (
    5.00000, 4.56909, 3.28698, 1.18523, -1.68441, -5.25126, -9.42752, -14.1103, -19.1844, -24.5248,
    -30.0000, -35.4752, -40.8156, -45.8897, -50.5725, -54.7487, -58.3156, -61.1852, -63.2870, -64.5691,
    -65.0000, -64.5691, -63.2870, -61.1852, -58.3156, -54.7487, -50.5725, -45.8897, -40.8156, -35.4752,
    -30.0000, -24.5248, -19.1844, -14.1103, -9.42752, -5.25126, -1.68441, 1.18523, 3.28698, 4.56909,
    5.00000,
)
TABLE8_ACCEL_G = (
    0.0, -0.445157, -0.879353, -1.29190, -1.67263, -2.01218, -2.30218, -2.53549, -2.70637, -2.81061,
    -2.84565, -2.81061, -2.70637, -2.53549, -2.30218, -2.01218, -1.67263, -1.29190, -0.879353, -0.445157,
    -1.02153e-08, 0.445157, 0.879353, 1.29190, 1.67263, 2.01218, 2.30218, 2.53549, 2.70637, 2.81061,
    2.84565, 2.81061, 2.70637, 2.53549, 2.30218, 2.01218, 1.67263, 1.29190, 0.879353, 0.445157,
    2.04306e-08,
)
TABLE8_JERK = (
    -34543.6, -34118.3, -32852.9, -30778.6, -27946.4, -24426.0, -20304.2, -15682.5, -10674.6, -5403.81,
    -6.20022e-05, 5403.81, 10674.6, 15682.5, 20304.2, 24426.0, 27946.4, 30778.6, 32852.9, 34118.3,
    34543.6, 34118.3, 32852.9, 30778.6, 27946.4, 24426.0, 20304.2, 15682.5, 10674.6, 5403.81,
    1.86007e-04, -5403.81, -10674.6, -15682.5, -20304.2, -24426.0, -27946.4, -30778.6, -32852.9, -34118.3,
    -34543.6,
)

# Section I.B-C, equations (22)-(27) and the Table 1 estimate.
PEAKS_POLYNOMIAL = {"ymax": 6.081, "vmax": 71.56, "amax_g": 3.4}
PEAKS_CYCLOIDAL = {"ymax": 6.055, "vmax": 65.0, "amax_g": 2.85, "jerk_end": 34543.6}
TABLE1_ACCEL_FACTORS_AS_OCR = {"4-5-6-7": 7.3, "cycloidal": 6.3}
TABLE1_ESTIMATE_G = 2.9

# Section III.D, equations (64)-(72), Hz, with the stiffness each is printed for.
RESONANCES = {
    "lens_kcd2000": 129.0,  # (65)
    "lens_kcd5000": 205.0,  # (66)
    "photoreceptor": 30.0,  # (68)
    "cam_kmc10000": 312.0,  # (69)
    "cam_kmc50000": 698.0,  # (70), printed 'KMC = 5000'
    "cam_lens_kmc10000": 213.0,  # (71)
    "cam_lens_photoreceptor": 117.0,  # (72), printed 'KMC = 20,000'
}
# Section III.E, equation (74): critical damping (lbf-s/in) and the ratios used.
CRITICAL_DAMPING = {"lens_kcd2000": 4.9, "lens_kcd5000": 7.7, "photoreceptor": 4.89}
DAMPING_RATIOS = {"lens_kcd2000": 0.104, "lens_kcd5000": 0.066, "photoreceptor": 0.050, "cam_kmc10000": 0.052}

# Table 5, KMC = 50000: the two surviving columns (the OCR kept no P-P values).
TABLE5 = {100: (0.172, 0.072), 500: (0.0769, 0.36), 2000: (0.0385, 1.44)}  # KCD: (tau, Fa)

# Section IV.B: times of the friction-force steps (s); OCR '.1^75' is the cycloidal's second.
FRICTION_STEPS = {"polynomial": (0.0225, 0.1625), "cycloidal": (0.0175, None)}
FRICTION_RESIDUAL_CHANGE = 20.0  # %, 'approximately 20%', no sign given
FRICTION_CF005_INCREASES_WITH_KMC = True  # 'A very small increase for a stiffer cam drive' (CF = .05, KMC 10000 -> 50000)
FRICTION_FDD = {1.0: 1.16, 0.05: 0.06}  # lbf, equation (78)

# Section III.F / IV.C.
SURFACE_ERROR = {"freq_1deg": 128.5, "freq_05deg": 257.0, "accel_error": 66.12, "amplification_1deg": 5.56,
                 "pp_lens_05deg": 0.002, "accel_percent_of_max": 0.05}

# Section IV.A.
JUMP = {("cycloidal", 2000): True, ("cycloidal", 5000): False, ("polynomial", 2000): True, ("polynomial", 5000): True}
# Implied, not stated: the thesis names the jumps at 2000 and 5000 only and recommends stiffer drives against them.
JUMP_IMPLIED = {("cycloidal", 10000): False, ("cycloidal", 50000): False, ("polynomial", 10000): False, ("polynomial", 50000): False}
CONTACT_MIN_CYCLOIDAL_KMC5000 = 0.7  # lbf
PHOTORECEPTOR_PP_CYCLOIDAL_KMC10000 = 0.002  # in
LENS_PP_POLYNOMIAL_KMC10000 = 0.0018  # in, at 120 Hz
LENS_PP_CYCLOIDAL_KMC10000_BELOW = 0.0002  # in ('less than')
LENS_FREQUENCY = (120.0, 129.0)  # Hz, the lens mode seen in the runs
PHOTORECEPTOR_FREQUENCY = 30.0

# The thesis's own words for what each simulated number is (OCR errors corrected; a number
# the OCR lost is shown as [lost]). Page numbers are the thesis's (printed at the top of a page).
QUOTES = {
    "pp_definition": "p. 70: \u201cThe numbers recorded are the maximum values for the peak-to-peak, vibratory motion at the "
                     "\u2018start of scan\u2019 (t = .2 sec) of the cam cycle.\u201d Table 6 (pp. 83-86): \u201cDisplacements At The Start "
                     "Of Scan, t = .2 sec, P-P max (inches) / Frequency (Hz), KCD = 2000 lbf/inch ... Plotted t = .2-.3\u201d; p. 68: "
                     "\u201cthe plotted data are excursions from the theoretic values (i.e., errors) ... XC - 5.0*t\u201d.",
    "lens_poly": "p. 82: \u201c[Table 6 shows] a maximum amplitude of .0018\u2033 peak to peak at 120 Hz on the lens mass for the case "
                 "of the polynomial with KMC = 10,000 lbf/in, and KCD = 2000 lb/in.\u201d",
    "lens_cyc": "p. 82: \u201cThe similar case of the cycloidal has a lens mass maximum amplitude of less than .0002\u2033.\u201d",
    "photoreceptor_pp": "pp. 82, 87: \u201cthe polynomial has a maximum P-P amplitude of [lost] where the Cycloidal has an amplitude "
                        "of .002\u2033.\u201d",
    "modes_observed": "p. 73: \u201cthe resonant behavior of the photoreceptor mass was clearly observable at 30 Hz in all the runs, "
                      "as was the resonance of the lens mass-follower spring at 120 and 200 Hz.\u201d p. 82: \u201cThe photoreceptor "
                      "mass is vibrating at its resonant frequency of 30 Hz in both the above cases\u201d (the 30 Hz of (68)).",
    "lens_120": "p. 87 (KMC = 50,000): \u201cthe polynomial vibratory amplitudes appear higher, [lost] peak to peak at 120 Hz on the "
                "lens mass versus the Cycloidal amplitude of [lost] at 120 Hz.\u201d",
    "jump": "pp. 87, 89: \u201cthe Cycloidal profile caused \u2018follower jump\u2019 ... for values of cam drive spring stiffness of 2000 "
            "lbf/in, but at 5000 lbf/in this did not occur, see Figure 28. With KMC = 5000 the follower force did go to +.7 lbf, "
            "however, almost opening with the cycloidal. The seventh order equation had follower \u2018jump\u2019 at a value of "
            "KMC = 2000 and 5000 lbf/in.\u201d",
    "friction_steps": "p. 90: \u201cThe result of this simulation is a step in force that takes place at approximately t = .0225 sec "
                      "and again at .1625 sec for the 7th order curves, and at t = .0175 sec and again at .1[?]75 sec for the "
                      "cycloidal curve.\u201d FD6 = FSW(1DXD, FDD, 0., -FDD) steps where the lens velocity 1DXD changes sign.",
    "friction_change": "p. 92: \u201cthe effect of a wide variation in friction CF = .05 to 1.0 yielded a small difference in residual "
                       "vibration of approximately 20%. (Residual vibration being the effect of the frictional force reversal as "
                       "observed after t = .2 sec).\u201d p. 91: KMC 10,000 and 50,000, 7th order curve, Table 6 p. 84.",
    "friction_stiffer": "p. 91: \u201cThe results show a residual P-P value of [lost] at 120 Hz for CF = .05 KMC = 10,000 and [lost] at "
                        "120 Hz for CF = .05 KMC = 50,000. A very small increase for a stiffer cam drive.\u201d",
    "amplification": "p. 93: \u201cThe results of this model show a peak to peak vibration level of the lens mass to be about [lost] at "
                     "128 Hz with a [lost] zero to peak displacement error at 1.0 degree cutting increments for values of KCD = 2000 "
                     "lbf/inch KMC = 10,000 or 50,000 lbf/inch (See Table 6 pg. 84). This error is far in excess of the similar runs "
                     "... without surface error. The error for this case listed in Table 6, pg. 83 is approximately [lost] at 120 Hz "
                     "... Amplification of the surface error is 5.56:1.\u201d The case of Table 6 p. 83 is the .0018 in of p. 82.",
    "surface_05deg": "p. 94: \u201cFrom Table 6, Pg. 84, for KCD = 2000 lb/in, KMC = 10,000 lb/in, the P-P lens amplitude in "
                     "displacement was .002\u2033, as compared to [lost] without surface error ... This run showed lens vibration at "
                     "both 120 Hz (the frequency of the lens-follower system) and the 257 Hz of the error source.\u201d",
    "a4_listing": "p. 116, Appendix C \u2018Program Constants\u2019: \u201cA5 4.59375+08  A4 -2.29687+08  A3 3.67500+07  A2 "
                  "-1.83750+06\u201d (six significant digits for every constant).",
}
# The thesis's no-error lens p-p of Table 6 p. 83 (polynomial, KMC 10000), the denominator of its 5.56.
AMPLIFICATION_DENOMINATOR = LENS_PP_POLYNOMIAL_KMC10000
