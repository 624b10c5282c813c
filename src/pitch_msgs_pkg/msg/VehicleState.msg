# Full state of the pitch-plane truck model (Eq. 20 of Cao, Rakheja and Su), one sample.
# SI units. x forward, z up, pitch positive nose-down. Vertical displacements are deviations
# from static equilibrium; loads and forces are totals (static + dynamic).
std_msgs/Header header           # stamp: simulation time; frame_id: "sprung_cg"
uint64 step                      # simulation step index (1 ms steps)

# longitudinal
float64 distance                 # distance travelled x (m)
float64 speed                    # forward speed V = dx/dt (m/s)
float64 accel_x                  # longitudinal acceleration (m/s^2), negative when braking

# sprung mass
float64 bounce                   # sprung c.g. vertical displacement zs (m), up positive
float64 bounce_rate              # (m/s)
float64 bounce_accel             # (m/s^2)
float64 pitch                    # pitch angle phi (rad), positive nose-down
float64 pitch_rate               # (rad/s)
float64 pitch_accel              # (rad/s^2)

# unsprung masses and wheels
float64 unsprung_front           # front axle vertical displacement zuf (m), up positive
float64 unsprung_rear            # rear axle vertical displacement zur (m)
float64 wheel_speed_front        # front wheel spin omega_f (rad/s)
float64 wheel_speed_rear         # rear wheel spin omega_r (rad/s)

# suspension, tires, braking
float64 deflection_front         # front suspension compression zuf - (zs - Lf*phi) (m), positive = compressed, 0 at static equilibrium
float64 deflection_rear          # rear suspension compression zur - (zs + Lr*phi) (m)
float64 tire_load_front          # front tire normal load Fzf, total (N), >= 0
float64 tire_load_rear           # rear tire normal load Fzr, total (N), >= 0
float64 tire_load_static_front   # front static tire load (N): DLC = (Fz - Fz_static) / Fz_static
float64 tire_load_static_rear    # rear static tire load (N)
float64 brake_force_front        # front longitudinal tire force fxf (N), positive = rearward (braking)
float64 brake_force_rear         # rear longitudinal tire force fxr (N)
float64 slip_front               # front longitudinal slip (V - omega*r)/V (-), 0..1 when braking
float64 slip_rear                # rear longitudinal slip (-)
float64 brake_torque_front       # applied front brake torque (N m)
float64 brake_torque_rear        # applied rear brake torque (N m)
float64 road_front               # road elevation under the front axle z0f (m)
float64 road_rear                # road elevation under the rear axle z0r (m)
float64 brake_pressure           # treadle pressure over the step ending at this sample (kPa)
float64 brake_demand_time        # simulation time of the brake demand the vehicle follows (s); NaN if none

# geometry, so a consumer can compute the paper's measures without the vehicle's parameters
float64 cg_to_front              # Lf: sprung c.g. to front axle (m)
float64 cg_to_rear               # Lr: sprung c.g. to rear axle (m)

# input health (realtime mode): a held (stale) input is flagged, never a silent zero
uint8 STALE_NONE=0
uint8 STALE_ROAD=1
uint8 STALE_BRAKE=2
uint8 stale_inputs               # bit mask of STALE_* flags
uint64 stale_road_steps          # steps so far that ran on a held road value
uint64 stale_brake_steps         # steps so far that ran on a held brake command
