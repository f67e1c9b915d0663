# A batch of consecutive nip-state samples at a fixed sample period, for high sample rates.
# Sample i has time header.stamp + i * sample_period. All arrays have the same length.
# Field meanings, units and sign conventions as in NipState.msg.
std_msgs/Header header      # stamp = time of the first sample (i = 0)

float64 sample_period       # s, time between consecutive samples

float64[] x1                  # m, displacement of roll 1 (+ into the nip)
float64[] x2                  # m, displacement of roll 2 (+ away from the nip)
float64[] v1                  # m/s, velocity of roll 1
float64[] v2                  # m/s, velocity of roll 2
float64[] penetration         # m, nip penetration delta = delta0 + x1 - x2
float64[] contact_half_width  # m, half-width of the contact zone
float64[] contact_force       # N, contact force between the rolls
bool[] contact_lost           # true where contact_force == 0 (see NipState.msg; docs/model.md eq. (8))
