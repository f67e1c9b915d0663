# One sample of the soft-nip state (Yuan & Jarvenpaa 2009 two-roll model).
# Sign conventions: +x1 presses roll 1 into the nip; +x2 moves roll 2 away from the nip.
# x1, x2, v1, v2 are measured from the static equilibrium of the nominal nip load.
# header.stamp is the simulation/measurement time of the sample; header.frame_id names the nip frame.
std_msgs/Header header

float64 x1                  # m, displacement of roll 1 (+ into the nip)
float64 x2                  # m, displacement of roll 2 (+ away from the nip)
float64 v1                  # m/s, velocity of roll 1 (dx1/dt)
float64 v2                  # m/s, velocity of roll 2 (dx2/dt)
float64 penetration         # m, nip penetration delta = delta0 + x1 - x2
float64 contact_half_width  # m, half-width of the contact zone in the machine direction
float64 contact_force       # N, contact force between the rolls (0 when contact is lost)
bool contact_lost           # true when contact_force == 0: the rolls have separated (penetration <= 0),
                            # or they touch but the contact carries no load (docs/model.md eq. (8))
