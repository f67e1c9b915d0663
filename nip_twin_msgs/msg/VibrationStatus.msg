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
float64 measured_amplitude        # signal_unit (m or N), vibration amplitude (envelope) of the measured signal
float64 measured_frequency        # Hz, dominant vibration frequency
float64 measured_growth_rate      # 1/s, slope of the log-envelope (> 0: growing)

# predicted (twin, at the current operating point)
float64 limit_cycle_amplitude     # signal_unit (m or N), predicted limit-cycle amplitude of the signal (NaN if none)
float64 rightmost_root_real       # 1/s, real part of the rightmost characteristic root
float64 rightmost_root_imag       # rad/s, imaginary part of the rightmost characteristic root
float64 critical_thickness        # m, cover thickness at the stability boundary
float64 chatter_frequency         # Hz, predicted chatter (barring) frequency
float64 stability_margin          # 1/s, -Re(lambda) of the rightmost root (> 0: stable)
float64 amplitude_ratio           # 1, measured amplitude / predicted limit-cycle amplitude
bool predicted_stable             # true if all characteristic roots have Re < 0

uint8 regime                      # one of the REGIME_* constants

# ---- added with the monitor node (issue 5) ----
# Units: measured_amplitude and limit_cycle_amplitude are in the units of the measured signal,
# signal_unit: "m" for a displacement (x1 or x1 - x2), "N" for the contact force.
# amplitude_ratio, stability_margin, growth_rate_error: NaN when a side is missing.
uint8 CYCLE_NONE=0                # no normal-form branch at this thickness
uint8 CYCLE_SUBCRITICAL=1         # unstable cycle: disturbance the stable nip absorbs before jumping
uint8 CYCLE_SUPERCRITICAL=2       # stable cycle: expected settled amplitude past the boundary

string signal                     # measured quantity: "x1", "x1_minus_x2" or "force"
string signal_unit                # "m" or "N"
float64 last_sample_time          # s, stamp (as seconds) of the last sample included in the estimates
bool amplitude_valid              # estimator warm-up passed (see docs/monitor.md)
bool frequency_valid
bool growth_rate_valid

string prediction_state           # "none" (no operating point), "pending", "ready", "failed: <reason>"
float64 operating_speed           # m/s, operating point the prediction is for
float64 operating_thickness       # m
uint8 limit_cycle_kind            # one of the CYCLE_* constants
float64 limit_cycle_amplitude_x1  # m, predicted cycle (the periodic orbit at this point) as an amplitude of x1 (NaN if none)
float64 limit_cycle_thickness     # m, the Hopf point (crossing) whose orbit branch gives the cycle
string limit_cycle_meaning        # what the predicted cycle amplitude means at this point
bool limit_cycle_extrapolated     # no computed periodic-orbit branch reaches the point: the normal
                                  # form's cycle as a fallback (the reason in limit_cycle_meaning)
float64 growth_rate_error         # 1/s, measured_growth_rate - rightmost_root_real
float64 nearest_stable_speed      # m/s, the current speed if stable, else the nearest stable one

float64 input_age                 # s, wall time since the last accepted sample
uint64 samples_accepted           # samples used by the estimators (since start)
uint64 samples_nonfinite          # skipped: NaN/inf stamp or value
uint64 samples_out_of_order       # skipped: duplicate or earlier stamp
uint64 input_resets               # estimator restarts after input gaps
uint64 samples_missing            # samples never received, inside short (bridged) input gaps
# Noise and uncertainty of the measured estimates (nip_twin.estimators: noise.py, uncertainty.py)
float64 noise_floor               # signal_unit, in-band noise amplitude the estimator measures online (NaN until known)
float64 snr_db                    # dB, in-band signal-to-noise ratio of the measured amplitude (estimates valid from 6 dB)
float64 amplitude_se              # signal_unit, standard error of measured_amplitude
float64 frequency_se              # Hz, standard error of measured_frequency
float64 growth_rate_se            # 1/s, standard error of measured_growth_rate
bool contact_lost                 # contact loss seen within contact_lost_hold_s

uint8 level                       # diagnostic level: 0 OK, 1 WARN, 2 ERROR, 3 STALE (diagnostic_msgs/DiagnosticStatus)
string message                    # why: every condition that set the level

# The twin synchronised with the plant (nip_twin/replay/live.py; docs/monitor.md "The twin
# synchronised with the plant"): restarted from the received x1 - x2 every revolution, its
# one-revolution-ahead prediction error. Only for signal x1_minus_x2 (NaN, false otherwise).
float64 innovation_rms            # m, RMS of received minus predicted x1 - x2 (last ~10 revolutions; NaN until known)
float64 innovation_ratio          # 1, innovation_rms / the sensor noise floor of x1 - x2 (~1: the twin follows the plant)
bool model_mismatch               # innovation_ratio > 2: the twin's dynamics are not the plant's
# ---- barring on the web (issue 24; nip_twin/web_marks.py, docs/monitor.md "Barring on the web") ----
# From measured_frequency (NaN until frequency_valid) and operating_speed; roll 1 is the covered
# roll (circumference cover_circumference_m), roll 2 the steel roll (2 pi radius2_m).
float64 mark_spacing              # m, mark spacing on the sheet: operating_speed / measured_frequency
float64 mark_spacing_se           # m, its standard error from frequency_se (NaN if unknown)
float64 marks_per_rev_roll1       # 1, marks per revolution of roll 1: C1 / mark_spacing = f / f_rot1
float64 marks_per_rev_roll2       # 1, marks per revolution of roll 2: C2 / mark_spacing = f / f_rot2
float64 marks_per_rev_se_roll1    # 1, standard error of marks_per_rev_roll1 (from frequency_se)
float64 marks_per_rev_se_roll2    # 1, standard error of marks_per_rev_roll2
int32 marks_nearest_roll1         # 1, nearest integer to marks_per_rev_roll1 (0 if unknown)
int32 marks_nearest_roll2         # 1, nearest integer to marks_per_rev_roll2
float64 marks_closeness_roll1     # 1, |marks_per_rev_roll1 - marks_nearest_roll1| in [0, 0.5] (NaN if unknown)
float64 marks_closeness_roll2     # 1, same for roll 2
string marks_close_roll           # rolls whose ratio is within web_marks.CLOSE_THRESHOLD of an integer
                                  # ("roll1", "roll2", "roll1,roll2" or ""): the cover may take the pattern
