# Design 3 of the paper (ref. c31): Design 1 material, longer (106 mm).
# Actuator design preset (Table II of the paper); SI units throughout.
# Values marked ASSUMPTION are not given by the paper; the reason follows each.
/**:
  ros__parameters:
    design:
      name: design3
      # Table II: Young's modulus E, Pa.
      youngs_modulus: 340000.0
      # Table II prints M in newtons: the finger's weight, N.  Mass = weight / g0.
      weight: 0.2
      # Table II: length L, m ("0.94 m" for Designs 1-2 is 0.094 m, as the authors' code uses).
      length: 0.106
      # DERIVED: I (m^4) is not printed; this is the I for which eq. (6) with the mass
      # weight / g0 gives the "Estimated" column (1.422 rad/s).
      second_moment_of_area: 6.814144e-10
      # Table II "Estimated" wn, rad/s; kept for the report and checked against eq. (6).
      estimated_natural_frequency: 1.422
      # Table II "True" wn and its spread, rad/s (hardware step-response fits).
      true_natural_frequency: 1.523
      true_natural_frequency_spread: 0.046
      # Section III-A: zeta = 0.6 +- 0.1 from step-response fits.
      damping_ratio: 0.6
      damping_ratio_spread: 0.1
      # ASSUMPTION: static gain theta/P, rad/Pa; longer beam bends further per Pa (theta = F L^2 / 2EI): pi/2 rad at 45 kPa.
      static_gain: 3.4907e-05
      # ASSUMPTION: safe gauge pressure, Pa; keeps the silicone in its linear range with
      # margin above the pressure of the largest commanded angle (well inside 0-80 psi).
      safe_pressure: 90000.0
      # ASSUMPTION: air volume inside the finger at rest, m^3 (chamber geometry not printed).
      chamber_volume: 1.7e-05
      # ASSUMPTION: largest commandable bending angle, rad (120 deg).
      max_angle: 2.0944
    # DERIVED: robustness weight W_T(s) (descending powers of s) from seven simulated step runs
    # of this design's family: `identify --simulate 7 --seed 1 --design design3 --nominal preset`.
    # Replace it with your actuators' own (README: identify, design, verify).
    robustness:
      weight_numerator: [0.03030436, 0.44889731, 0.16275041]
      weight_denominator: [0.00698759, 1.40087253, 1.0]
      on_failure: refuse
