# Design 4 of the paper (ref. c3): stiff material (E = 10 MPa), 60 mm, different shape.
# Actuator design preset (Table II of the paper); SI units throughout.
# Values marked ASSUMPTION are not given by the paper; the reason follows each.
/**:
  ros__parameters:
    design:
      name: design4
      # Table II: Young's modulus E, Pa.
      youngs_modulus: 10000000.0
      # Table II prints M in newtons: the finger's weight, N.  Mass = weight / g0.
      weight: 0.04
      # Table II: length L, m ("0.94 m" for Designs 1-2 is 0.094 m, as the authors' code uses).
      length: 0.06
      # DERIVED: I (m^4) is not printed; this is the I for which eq. (6) with the mass
      # weight / g0 gives the "Estimated" column (8.709 rad/s).
      second_moment_of_area: 5.568631e-11
      # Table II "Estimated" wn, rad/s; kept for the report and checked against eq. (6).
      estimated_natural_frequency: 8.709
      # Table II "True" wn and its spread, rad/s (hardware step-response fits).
      true_natural_frequency: 10.42
      true_natural_frequency_spread: 0.094
      # Section III-A: zeta = 0.6 +- 0.1 from step-response fits.
      damping_ratio: 0.6
      damping_ratio_spread: 0.1
      # ASSUMPTION: static gain theta/P, rad/Pa; stiff material needs more pressure: pi/2 rad at 130 kPa.
      static_gain: 1.2083e-05
      # ASSUMPTION: safe gauge pressure, Pa; keeps the silicone in its linear range with
      # margin above the pressure of the largest commanded angle (well inside 0-80 psi).
      safe_pressure: 220000.0
      # ASSUMPTION: air volume inside the finger at rest, m^3 (chamber geometry not printed).
      chamber_volume: 6.0e-06
      # ASSUMPTION: largest commandable bending angle, rad (120 deg).
      max_angle: 2.0944
    # DERIVED: robustness weight W_T(s) (descending powers of s) from seven simulated step runs
    # of this design's family: `identify --simulate 7 --seed 1 --design design4 --nominal preset`.
    # Replace it with your actuators' own (README: identify, design, verify).
    robustness:
      weight_numerator: [0.00173664, 0.0362601, 0.18484656]
      weight_denominator: [0.00028263, 0.03362296, 1.0]
      on_failure: refuse
