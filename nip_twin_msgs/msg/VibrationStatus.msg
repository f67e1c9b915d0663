# Monitor output: measured vibration of one nip against the twin's prediction.
uint8 REGIME_UNKNOWN=0            # not enough data, or no prediction yet
uint8 REGIME_STABLE=1             # predicted stable and measured vibration decaying / small
uint8 REGIME_STABLE_NEAR_CYCLE=2  # predicted stable, but measured amplitude near the (subcritical) limit cycle
uint8 REGIME_GROWING=3            # measured vibration growing
uint8 REGIME_LIMIT_CYCLE=4        # settled at a finite-amplitude vibration (barring)
uint8 REGIME_CONTACT_LOST=5       # the rolls separate during the vibration

std_msgs/Header header
string nip_name                   # name of the nip (diagnostics hardware id)

# measured (online estimators)
float64 measured_amplitude        # m, vibration amplitude (envelope) of the measured signal
float64 measured_frequency        # Hz, dominant vibration frequency
float64 measured_growth_rate      # 1/s, slope of the log-envelope (> 0: growing)

# predicted (twin, at the current operating point)
float64 limit_cycle_amplitude     # m, predicted limit-cycle amplitude (NaN if none)
float64 rightmost_root_real       # 1/s, real part of the rightmost characteristic root
float64 rightmost_root_imag       # rad/s, imaginary part of the rightmost characteristic root
float64 critical_thickness        # m, cover thickness at the stability boundary
float64 chatter_frequency         # Hz, predicted chatter (barring) frequency
float64 stability_margin          # 1/s, -Re(lambda) of the rightmost root (> 0: stable)
float64 amplitude_ratio           # 1, measured amplitude / predicted limit-cycle amplitude
bool predicted_stable             # true if all characteristic roots have Re < 0

uint8 regime                      # one of the REGIME_* constants
