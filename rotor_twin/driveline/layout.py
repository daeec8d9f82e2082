"""Index layout of the packed arrays the numba kernels exchange (parameters, state, outputs).

The kernels take plain float64 arrays so that numba compiles them once and the per-step call is
cheap; these module constants name the slots.  All values are SI (rad, rad/s, N m, W, s).

Parameter vector ``p`` (built by :meth:`rotor_twin.driveline.DrivelineParams.from_spec`)::

    P_RHO             air density [kg/m^3]          P_RADIUS          rotor radius R [m]
    P_INERTIA         plant inertia J [kg m^2]      P_TSR_FLOOR       smallest lambda in Cp/lambda [-]
    P_OMEGA_RATED     rated speed [rad/s]           P_MECH_POWER      rated mechanical power [W]
    P_EFFICIENCY      generator efficiency [-]      P_LOSS_DAMPING    loss damper c [N m s/rad]
    P_CUT_IN_SPEED    cut-in speed [rad/s]          P_CUT_OUT_WIND    cut-out wind [m/s]
    P_SPEED_TAU       speed-sensor filter [s]       P_CONST_POWER_PITCH  pitch for constant power [rad]
    P_TORQUE_RATE     torque rate limit [N m/s]     P_KP0, P_KI0      PI gains [s], [-] (rad per rad/s)
    P_PITCH_MIN/MAX   pitch limits [rad]            P_PITCH_RATE      pitch rate limit [rad/s]
    P_FEATHER         feather angle [rad]           P_PITCH_TAU       scheduler pitch filter [s]
    P_BRAKE_STATIC    holding torque [N m]          P_BRAKE_KINETIC   sliding torque [N m]
    P_WIND_TAU        wind filter time constant [s] (a property of the wind input, not the turbine)
    P_REGION2_START   start of K Omega^2 [rad/s]    P_REGION2_END     end of K Omega^2 [rad/s]
    P_RESTART_WIND    cut-back-in wind [m/s]        P_RESTART_DELAY   time below it before a restart [s]
    P_STOP_TIME       commanded normal stop [s] (inf: none; a property of the load case, not the turbine)

Table tuple ``tables`` (all 1-D float64)::

    T_CP_PITCH [rad] (np,), T_CP_TSR [-] (nt,), T_CP row-major (np * nt,),
    T_GEN_SPEED [rad/s] (ng,), T_GEN_TORQUE [N m] (ng,), T_GK_PITCH [rad] (nk,), T_GK_FACTOR [-] (nk,)
"""

__all__ = [
    "P_RHO", "P_RADIUS", "P_INERTIA", "P_TSR_FLOOR", "P_OMEGA_RATED", "P_MECH_POWER", "P_EFFICIENCY",
    "P_LOSS_DAMPING", "P_CUT_IN_SPEED", "P_CUT_OUT_WIND", "P_SPEED_TAU", "P_CONST_POWER_PITCH", "P_TORQUE_RATE",
    "P_KP0", "P_KI0", "P_PITCH_MIN", "P_PITCH_MAX", "P_PITCH_RATE", "P_FEATHER", "P_PITCH_TAU",
    "P_BRAKE_STATIC", "P_BRAKE_KINETIC", "P_WIND_TAU", "P_REGION2_START", "P_REGION2_END", "P_RESTART_WIND",
    "P_RESTART_DELAY", "P_STOP_TIME", "N_PARAMS",
    "T_CP_PITCH", "T_CP_TSR", "T_CP", "T_GEN_SPEED", "T_GEN_TORQUE", "T_GK_PITCH", "T_GK_FACTOR", "N_TABLES",
    "X_TIME", "X_OMEGA", "X_THETA", "X_WIND_F", "X_OMEGA_F", "X_GEN_TORQUE", "X_PITCH", "X_PITCH_F",
    "X_PITCH_INT", "X_ABOVE_RATED", "X_MODE", "X_BELOW_S", "N_STATE",
    "Y_TIME", "Y_OMEGA", "Y_THETA", "Y_OMEGA_DOT", "Y_OMEGA_F", "Y_PITCH", "Y_GEN_TORQUE", "Y_AERO_TORQUE",
    "Y_LOSS_TORQUE", "Y_BRAKE_TORQUE", "Y_POWER", "Y_GEN_POWER", "Y_WIND", "Y_WIND_F", "Y_TSR", "Y_CP",
    "Y_REGION", "Y_FLAGS", "N_OUT",
    "FLAG_CONSTANT_POWER", "FLAG_SHUTDOWN", "FLAG_BRAKE", "FLAG_HELD", "FLAG_EXTERNAL_TORQUE",
    "FLAG_EXTERNAL_PITCH", "FLAG_RESTART", "MODE_OPERATING", "MODE_STOPPED",
]

(P_RHO, P_RADIUS, P_INERTIA, P_TSR_FLOOR, P_OMEGA_RATED, P_MECH_POWER, P_EFFICIENCY, P_LOSS_DAMPING,
 P_CUT_IN_SPEED, P_CUT_OUT_WIND, P_SPEED_TAU, P_CONST_POWER_PITCH, P_TORQUE_RATE, P_KP0, P_KI0,
 P_PITCH_MIN, P_PITCH_MAX, P_PITCH_RATE, P_FEATHER, P_PITCH_TAU, P_BRAKE_STATIC, P_BRAKE_KINETIC,
 P_WIND_TAU, P_REGION2_START, P_REGION2_END, P_RESTART_WIND, P_RESTART_DELAY, P_STOP_TIME) = range(28)
N_PARAMS = 28

T_CP_PITCH, T_CP_TSR, T_CP, T_GEN_SPEED, T_GEN_TORQUE, T_GK_PITCH, T_GK_FACTOR = range(7)
N_TABLES = 7

# Plant state x_k (the values at time t_k, before step k is applied).
X_TIME = 0          # t_k [s]
X_OMEGA = 1         # rotor speed Omega [rad/s]
X_THETA = 2         # shaft angle theta [rad] (integral of Omega)
X_WIND_F = 3        # filtered wind the rotor sees [m/s]
X_OMEGA_F = 4       # speed-sensor filter output [rad/s]
X_GEN_TORQUE = 5    # generator torque applied in the previous step (rate-limiter memory) [N m]
X_PITCH = 6         # blade pitch applied in the previous step [rad]
X_PITCH_F = 7       # pitch filtered for the gain scheduler [rad]
X_PITCH_INT = 8     # pitch PI integral term [rad]
X_ABOVE_RATED = 9   # 1.0 if the filtered speed was above rated at the previous step, else 0.0
X_MODE = 10         # supervisor mode at the previous step: MODE_OPERATING or MODE_STOPPED
X_BELOW_S = 11      # while stopped: time the filtered wind has stayed at or below the restart wind [s]
N_STATE = 12

MODE_OPERATING = 0.0    # producing (or idling below cut-in): the controllers act
MODE_STOPPED = 1.0      # cut out or stopped on command: zero torque, feather, disc brake

# Outputs y_k of step k: values at t_k and the torques/pitch applied over [t_k, t_k + dt).
(Y_TIME, Y_OMEGA, Y_THETA, Y_OMEGA_DOT, Y_OMEGA_F, Y_PITCH, Y_GEN_TORQUE, Y_AERO_TORQUE, Y_LOSS_TORQUE,
 Y_BRAKE_TORQUE, Y_POWER, Y_GEN_POWER, Y_WIND, Y_WIND_F, Y_TSR, Y_CP, Y_REGION, Y_FLAGS) = range(18)
N_OUT = 18

# Bits of Y_FLAGS (stored as a float, read back as int).
FLAG_CONSTANT_POWER = 1     # generator in constant-power mode (pitch > 1 deg and speed > cut-in)
FLAG_SHUTDOWN = 2           # stopped (cut out, waiting to cut back in, or on command): zero torque, feather
FLAG_BRAKE = 4              # disc brake engaged
FLAG_HELD = 8               # rotor held at standstill by the brake (static friction)
FLAG_EXTERNAL_TORQUE = 16   # generator torque came from an external command
FLAG_EXTERNAL_PITCH = 32    # pitch came from an external command
FLAG_RESTART = 64           # the supervisor cut back in at this step (first operating step after a stop)
