"""The pinned golden scenarios, in one place (the same values as the Rust and C tests pin).

Monte Carlo: `src/lib.rs`, module `golden` (checked by tests/replay.rs and, through C,
tests/capi_examples.rs). DMD: tests/dmd_replay.rs, `golden_state_hash`. When a kernel change
re-pins a golden there, update it here too: these are the only copies the Python tests read.
"""

# --- Monte Carlo: 500 spheres, 6 d x 6 d, seed 20240611, a pour and 5 lifts of γ = 0.25 ---
MC_CONFIG = dict(particles=500, box_x=6.0, box_z=6.0, seed=20_240_611)
MC_TAPS = 5
MC_GAMMA = 0.25
MC_HASH = 0x086C_9390_9C72_AF2E
MC_FRACTION_BITS = 0x3FE2_6A13_5B08_0627  # v = 0.575448682590097
MC_TRIALS = 12_731_488
MC_SNAPSHOT = (12_204, 0x41E9_A48F_DD39_3B06)  # (length, FNV-1a 64 of the bytes)

# --- DMD: 200 spheres, 5 d x 5 d, seed 7, paper material and tap; a pour and 2 paper taps ---
DMD_CONFIG = dict(particles=200, box_x=5.0, box_z=5.0, seed=7)
DMD_TAPS = 2
DMD_HASH = 0x2D92_5065_0DEE_7246
DMD_V = (0.625_651_5, 0.634_884_5, 0.641_001_2)  # v after the pour and each tap, to 5e-5
DMD_V_TOLERANCE = 5e-5
