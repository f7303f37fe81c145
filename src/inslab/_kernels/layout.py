"""The packed layouts the kernels share (indices and sizes; no code).

The Earth vector ``E``, the error vector ``err``, the ideal and real states, the stage buffer and
the shared output rows: :mod:`inslab._kernels.twin` describes each. All float64, SI.
"""

# Earth vector indices
E_A, E_E2, E_EPS, E_F, E_GKIND, E_GCONST, E_GAMMA_E, E_K, E_M, E_GM, E_U, E_CORIOLIS, E_GPROJ = range(13)
E_SIZE = 13
#: values of E[E_CORIOLIS]: 0 no W, 1 the full W, 2 W without its Coriolis part 2 U x v'
CORIOLIS_NONE, CORIOLIS_FULL, CORIOLIS_TRANSPORT_ONLY = 0.0, 1.0, 2.0

# error vector indices (must match inslab.errors.FACTORS order)
ER_TILT_X, ER_TILT_Y, ER_AZIMUTH, ER_TRACK, ER_DVX, ER_DVY, ER_DLAT, ER_DLON = range(8)
ER_DRIFT = 8        # 3
ER_BIAS = 11        # 2
ER_I1_OFF = 13      # 2
ER_I2_OFF = 15      # 2
ER_SCALE = 17       # 2
ER_I1_GAIN = 19     # 2
ER_I2_GAIN = 21     # 2
ER_CORR_GAIN = 23   # 3

N_ERR = 26
N_IDEAL = 8
N_REAL = 11
N_STAGE = 8
N_SHARED_OUT = 18
N_SIG = 5  # truth signals: a_xi, a_eta, a_zeta, hdot, h

#: error-vector entries that the kernels hold in gain form 1 + k (:func:`inslab._kernels.computer.gain_form`)
GAIN_ENTRIES = (ER_I2_GAIN, ER_I2_GAIN + 1, ER_SCALE, ER_SCALE + 1, ER_I1_GAIN, ER_I1_GAIN + 1,
                ER_CORR_GAIN, ER_CORR_GAIN + 1, ER_CORR_GAIN + 2)
