"""The layout of the noise data the kernels share: channels, packed coefficients, state rows,
the generator's pairs per step, the kinds of noise (plain constants, no numba)."""
from __future__ import annotations


# -- channels of the generator ----------------------------------------------------------------
#: channel numbers: a normal is (key, step, channel); channels 2p and 2p+1 share one hash
CH_GYRO = 0         # 3: gyro innovation x, y, z (white noise + Gauss-Markov, innovations form)
CH_ACCEL = 3        # 2: accel innovation x, y (white noise + Gauss-Markov, innovations form)
CH_RRW = 5          # 3: gyro rate random walk drive (last: the sets without it draw fewer pairs)
CH_GYRO0 = 8        # 3: gyro predictor initial state (step 0)
CH_ACCEL0 = 11      # 2: accel predictor initial state (step 0)
N_CHANNELS = 13
#: channel pairs per step (the counter is step * PAIRS_PER_STEP + pair)
PAIRS_PER_STEP = 16
#: the generator's step of alignment step 0: a member's alignment draws come from the same
#: stream (key) as its navigation draws, at steps ALIGNMENT_STEP0 + k (k = 0, 1, ... the
#: alignment's steps), which no navigation reaches (2^40 steps)
ALIGNMENT_STEP0 = 1 << 40

# -- packed coefficients (kernel layout): per axis, of innovations() --------------------------
P_GPHI = 0      # 3: exp(-tau / T)
P_GS = 3        # 3: innovation standard deviation sqrt(P + N^2 / tau)
P_GG = 6        # 3: predictor gain phi P / sqrt(P + N^2 / tau)
P_GV = 9        # 3: predictor standard deviation sqrt(sigma^2 - P) (initial state)
P_RRW = 12      # 3: K sqrt(tau)
P_APHI = 15     # 2: as P_GPHI .. P_GV for the accelerometers
P_AS = 17       # 2
P_AG = 19       # 2
P_AV = 21       # 2
N_PACKED = 23

# -- per-member noise state -------------------------------------------------------------------
S_GYRO = 0      # 3: gyro predictor [rad/s]
S_RRW = 3       # 3: gyro rate random walk state [rad/s]
S_ACCEL = 6     # 2: accel predictor [m/s^2]
N_STATE = 8

#: the noise kinds (sources of the error budget): name -> (settings key, axes)
KINDS = {
    "gyro_arw": ("gyro_arw", 3),
    "gyro_bias_instability": ("gyro_bias_instability", 3),
    "gyro_rrw": ("gyro_rrw", 3),
    "accel_vrw": ("accel_vrw", 2),
    "accel_bias_instability": ("accel_bias_instability", 2),
}

#: the spawn-key tag of the noise streams: member i uses SeedSequence(seed, spawn_key=(i, TAG))
NOISE_SPAWN_TAG = 0x6E6F6973  # "nois"
