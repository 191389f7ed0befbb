# Design 2 of the paper (ref. c31): softer silicone (E = 0.26 MPa), 94 mm.
# Actuator design preset (Table II of the paper); SI units throughout.
# Values marked ASSUMPTION are not given by the paper; the reason follows each.
/**:
  ros__parameters:
    design:
      name: design2
      # Table II: Young's modulus E, Pa.
      youngs_modulus: 260000.0
      # Table II prints M in newtons: the finger's weight, N.  Mass = weight / g0.
      weight: 0.24
      # Table II: length L, m ("0.94 m" for Designs 1-2 is 0.094 m, as the authors' code uses).
      length: 0.094
      # DERIVED: I (m^4) is not printed; this is the I for which eq. (6) with the mass
      # weight / g0 gives the "Estimated" column (1.372 rad/s).
      second_moment_of_area: 7.828006e-10
      # Table II "Estimated" wn, rad/s; kept for the report and checked against eq. (6).
      estimated_natural_frequency: 1.372
      # Table II "True" wn and its spread, rad/s (hardware step-response fits).
      true_natural_frequency: 1.141
      true_natural_frequency_spread: 0.046
      # Section III-A: zeta = 0.6 +- 0.1 from step-response fits.
      damping_ratio: 0.6
      damping_ratio_spread: 0.1
      # ASSUMPTION: static gain theta/P, rad/Pa; softer material bends further per Pa: pi/2 rad at 40 kPa.
      static_gain: 3.927e-05
      # ASSUMPTION: safe gauge pressure, Pa; keeps the silicone in its linear range with
      # margin above the pressure of the largest commanded angle (well inside 0-80 psi).
      safe_pressure: 80000.0
      # ASSUMPTION: air volume inside the finger at rest, m^3 (chamber geometry not printed).
      chamber_volume: 1.5e-05
      # ASSUMPTION: largest commandable bending angle, rad (120 deg).
      max_angle: 2.0944
    # DERIVED: robustness weight W_T(s) (descending powers of s) from seven simulated step runs
    # of this design's family: `identify --simulate 7 --seed 1 --design design2 --nominal preset`.
    # Replace it with your actuators' own (README: identify, design, verify).
    robustness:
      weight_numerator: [0.01323091, 0.75766455, 0.16208945]
      weight_denominator: [0.00609216, 2.52596171, 1.0]
      on_failure: refuse
