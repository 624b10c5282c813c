# Treadle pressure and brake torques of the emulated driver and brake system (Sec. 6 of the paper).
std_msgs/Header header           # stamp: simulation time the command applies from
uint8 PHASE_IDLE=0               # no demand yet
uint8 PHASE_REACTION_LAG=1       # demand made; driver reaction + system lag, no pressure yet
uint8 PHASE_RISE=2               # pressure rising linearly
uint8 PHASE_HOLD=3               # pressure held at its target
uint8 phase
float64 pressure                 # treadle pressure (kPa), >= 0
float64 torque_front             # front axle brake torque (N m), >= 0
float64 torque_rear              # rear axle brake torque (N m), >= 0
float64 demand_time              # simulation time of the brake demand (s); NaN if none yet
float64 valid_until              # simulation time up to which this command is known to hold (s)
# The actuation program itself (core.brake_actuation.BrakeActuation), so the vehicle evaluates
# torques_nm(t) at every step of its own clock exactly as the library does, for t <= valid_until.
float64 reaction_lag             # driver reaction + system lag between demand and pressure rise (s), >= 0
float64 rise_time                # duration of the linear pressure rise (s), > 0
float64 target_pressure          # held treadle pressure (kPa), >= 0
float64 torque_gain              # total brake torque per unit pressure (N m/kPa), >= 0
float64 front_share              # front axle share of the total torque (-), in [0, 1]; NaN: the vehicle's static tire-load split
