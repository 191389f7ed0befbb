# Syringe pump preset (paper Fig. 4: a lead-screw linear actuator pushing a syringe).
# The paper gives the model (eqs. 7-9) but none of these numbers; every value is an
# ASSUMPTION for a common 60 mL syringe on a small lead-screw actuator, reason alongside.
/**:
  ros__parameters:
    pump:
      # ASSUMPTION: lead l of the screw, m per revolution (common T8 lead screw, 8 mm).
      screw_lead: 0.008
      # ASSUMPTION: syringe inside diameter, m (a 60 mL syringe has about a 26.7 mm bore).
      bore_diameter: 0.0267
      # ASSUMPTION: usable plunger travel, m (60 mL / bore area is about 0.107 m; kept short of it).
      stroke: 0.105
      # ASSUMPTION: motor speed limit, rad/s (about 955 rpm: a 127 mm/s slider on an 8 mm lead).
      max_motor_speed: 100.0
      # ASSUMPTION: tubing air volume, m^3 (about 1 m of 1.6 mm bore tubing).
      tube_volume: 2.0e-6
      # Standard atmosphere, Pa absolute; the syringe is filled at ambient pressure.
      atmospheric_pressure: 101325.0
