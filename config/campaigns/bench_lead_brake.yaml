name: bench_lead_brake
description: >
  The campaign benchmark's load (benchmarks/bench_campaign.py): lead_brake_100kph over the
  speed v, the lead's deceleration to a standstill, the road's mu and the run's length
  (30-60 s), on the plant's whole spread (PV stiffness, friction, pad mu, mass, sensor noise),
  1000 Latin-hypercube points.
scenarios:
  - scenario: lead_brake_100kph
    name: lead_brake
    parameters:
      v: {range: [15, 35]}          # [m/s]
      decel: {range: [1.0, 5.0]}    # [m/s^2] the lead's, to a standstill
      mu: {range: [0.4, 1.0]}       # [-]
      T: {range: [30, 60]}          # [s] the run's length
    set:
      duration: T
      ego.speed: v
      acc.set_speed: v
      road.mu: mu
      vehicles.1.gap: 3.5 + 1.8 * v
      vehicles.1.speed: [[0, v], [4, v], [4 + v / decel, 0], ["max(T, 4 + v / decel)", 0]]
plant:
  stiffness: {range: [0.85, 1.15]}
  friction: {range: [0.7, 1.3]}
  pad_mu: {range: [0.8, 1.2]}
  mass: {range: [1.0, 1.4]}
  sensor_noise: {range: [0.5, 2.0]}
sampling: {method: lhs, count: 1000, seed: 1}
report:
  maps:
    - {x: decel, y: mu}
    - {x: v, y: decel}
