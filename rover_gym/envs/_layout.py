"""Array layouts shared by :mod:`rover_gym.envs.core` and its compiled kernels (no numba
import here, so the numpy backend never loads it)."""

# per-rover parameters, columns of ``rover`` (N, 9); TARGET: the episode's target speed
MASS, YAW_INERTIA, MU_Y, MU_X, STIFFNESS, LAG_DAMPING, GRAVITY, SLOPE, TARGET = range(9)
N_ROVER = 9
# geometry rows of ``geom`` (4, 2n)
WHEEL_X, WHEEL_Y, SIDE, FRONT = range(4)
# configuration floats, ``cfg`` (K,)
(
    MAX_DRIVE,
    MAX_DIFF,
    MAX_STEER,
    STEER_RATE_LIMIT,
    MAX_POWER,
    MAX_WHEEL_SPEED,
    ROLLING,
    SIGMA,
    SUBSTEP,
    CONTROL_DT,
    MAX_CROSS_TRACK,
    SPACING,
    A_DIST,
    B_DIST,
    WHEELBASE,
    M0,
    C1,
    W_PROGRESS,
    W_CROSS,
    W_HEADING,
    W_SPEED,
    W_EFFORT,
    W_RATE,
    R_REF,
    GRAVITY_OBS_SCALE,
    ROLLING_SPEED_SCALE,
) = range(26)
N_CFG = 26
REWARD_COLUMNS = (W_PROGRESS, W_CROSS, W_HEADING, W_SPEED, W_EFFORT, W_RATE)  # REWARD_TERMS order
# configuration integers, ``icfg``; SPEED_OBS: 1 if the observation ends with the target speed
MODE, SUBSTEPS, INTERACTION, MAX_STEPS, BACK, AHEAD, SPEED_OBS = range(7)
N_ICFG = 7
MODE_SLIP, MODE_ACKERMANN, MODE_TWO_ANGLE, MODE_FRONT = range(4)
# per-wheel outputs, rows of ``wheel_out`` (8, N, 2n)
(
    OUT_SLIP_ANGLE,
    OUT_STEER,
    OUT_FX,
    OUT_MOTOR,
    OUT_FY,
    OUT_MZ,
    OUT_FZ,
    OUT_UTILISATION,
) = range(8)
N_WHEEL_OUT = 8
# per-rover scalar outputs, rows of ``scalar_out`` (K, N)
(
    OUT_PROGRESS_TERM,
    OUT_CROSS_TERM,
    OUT_HEADING_TERM,
    OUT_SPEED_TERM,
    OUT_EFFORT_TERM,
    OUT_RATE_TERM,
    OUT_DRIVE_POWER,
    OUT_ROLLING_POWER,
    OUT_SLIDING_POWER,
    OUT_DRIVE_ENERGY,
    OUT_ROLLING_ENERGY,
    OUT_SLIDING_ENERGY,
    OUT_CROSS_TRACK,
    OUT_HEADING_ERROR,
    OUT_SPEED,
    OUT_PROGRESS,
    OUT_PATH_LENGTH,
    OUT_SLOPE,
    OUT_REWARD,
) = range(19)
N_SCALAR_OUT = 19
# flags, rows of ``flags`` (4, N)
FLAG_TERMINATED, FLAG_TRUNCATED, FLAG_SUCCESS, FLAG_UNSTABLE = range(4)
# after every control period both backends set state entries below this magnitude to zero:
# a coasting rover's speed decays exponentially and subnormal floats (below 2.2e-308) make
# x86 arithmetic 5-10x slower; no physical quantity here is meaningful below 1e-100
FLUSH_BELOW = 1e-100
# per-wheel rows of a block in the kernel, (2n, N_WHEEL_WORK, BLOCK): inputs, loads, the
# forces and slip rate of the last evaluation, then the quantities held over a control period
# (one constant-size chunk per wheel, so that the SIMD loops see fixed offsets)
W_COMMAND, W_STEER, W_COS, W_SIN, W_FZ = range(5)
W_MOTOR, W_DRIVE, W_FY, W_MZ, W_RATE, W_VL, W_VT, W_BODY_X, W_BODY_Y = range(5, 14)
C_LIMIT, C_MU_FZ, C_EXP_RATE, C_ROLL, C_SLIP_LIMIT, C_HALF_LIMIT = range(14, 20)
N_WHEEL_WORK = 20
# per-rover rows of a block, (N_LANE, BLOCK): the force and power sums over the wheels of one
# evaluation, then mass, yaw inertia, tire-lag damping and downhill weight
ACC_X, ACC_Y, ACC_YAW, ACC_DRIVE, ACC_ROLL, ACC_SLIDE = range(6)
N_ACC = 6
RB_MASS, RB_INERTIA, RB_DAMPING, RB_DOWN = range(6, 10)
N_LANE = 10
# rovers stepped together; a block of SIMD_MIN rovers or more runs its loops wheel by wheel
# over all lanes (SIMD code), a smaller one rover by rover (faster there, same bits)
BLOCK = 32
SIMD_MIN = 4
