# Operating point of one nip. Published (transient-local) whenever it changes.
std_msgs/Header header

float64 speed                # m/s, machine (web) speed
float64 speed_mpm            # m/min, the same speed in the unit operators use
float64 thickness            # m, cover (soft layer) thickness
float64 thickness_mm         # mm, the same thickness in millimetres
float64 nominal_force        # N, static (nominal) nip load at zero vibration
float64 nominal_penetration  # m, static penetration delta0 at the nominal load
float64 delay                # s, regenerative delay (time for one revolution of the covered roll)
string held                  # "load" or "penetration": which one is held when the thickness changes
