# nip_twin default parameters (ROS 2 parameter-file format).
# One file configures the library (NipParameters.from_yaml), the CLI (--config) and the nodes
# (--ros-args --params-file config/nip.yaml). SI units unless the name says otherwise.
# Why each value: docs/parameters.md.
/**:
  ros__parameters:
    # operating point
    speed_mpm: 490.0                 # surface speed [m/min]; paper: 480-540
    thickness_mm: 1.0                # cover thickness s [mm]; paper: s_c = 1 mm
    hold: load                       # thickness changes hold N0 ('load') or delta0 ('penetration'); docs/model.md section 5
    nominal_force_N: 60000.0         # N0 [N]; paper: about 60 kN
    nominal_penetration_m: 2.4605e-4 # delta0 [m], used only with hold: penetration, must be < thickness (delta0 of N0 at s = 1 mm)
    # rolls (identical, as the paper assumes)
    mass1_kg: 4000.0                 # modal mass, about half of a 0.55 m x 4.4 m steel roll
    mass2_kg: 4000.0
    stiffness1_N_per_m: 3.2e+8        # roll-alone frequency 45 Hz
    stiffness2_N_per_m: 3.2e+8
    damping1_Ns_per_m: 1.55e+4        # 0.68 % of critical for the roll alone
    damping2_Ns_per_m: 1.55e+4
    radius1_m: 0.275                 # covered roll; C = 2 pi R1 = 1.728 m
    radius2_m: 0.275
    cover_circumference_m: 1.728     # from the paper's delays (tau = C / v)
    face_width_m: 4.4                # paper
    # contact law (docs/model.md section 2, eqs. (5)-(8))
    contact_law: coefficient         # F_U given directly (the paper's constant form)
    contact_coefficient_N_per_m3: 2.5e+7   # F_U per unit face width
    elastic_modulus_Pa: 5.0e+6        # used only with contact_law: viscoelastic
    viscoelastic_beta: 0.1
    relaxation_time_s: 1.0e-3
    reference_speed_mpm: 500.0
    relaxation_fraction: 0.02        # c_e
    nip_damping_Ns_per_m: 0.59       # c_nip per unit face width
