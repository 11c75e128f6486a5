name: cut_out_map
description: >
  Where do the ACC and the emergency brake still stop the car before a stopped car that a
  cut-out reveals? cut_out_stopped_car over the speed v (ego, lead and ACC set speed alike),
  the road's mu and the ACC's time gap tau, which sets the gap at which the stopped car comes
  into view: the lead follows at the ACC's own gap (3.5 m + tau v) and leaves the lane at
  t = 4 s, 2 m before its front reaches the stopped car, so the stopped car is revealed
  3.5 m + tau v + 4.7 m (the lead's length) + 2 m ahead. The run lasts until the car has
  stopped on that road. Nominal plant, one noise seed: a deterministic map
  (docs/campaign_cut_out.md).
scenarios:
  - scenario: cut_out_stopped_car
    name: cut_out
    parameters:
      v: {range: [10, 30], steps: 11}        # [m/s] 36-108 km/h
      mu: {values: [0.3, 0.5, 0.7, 1.0]}     # [-] snow .. dry
      tau: {values: [1.0, 1.4, 1.8, 2.2]}    # [s] the ACC's time gaps (its four steps)
    set:
      ego.speed: v
      acc.set_speed: v
      acc.time_gap: tau
      road.mu: mu
      duration: 6 + 1.2 * v / (9.81 * mu)
      vehicles.1.gap: 3.5 + tau * v
      vehicles.1.speed: [[0, v], [60, v]]
      vehicles.1.in_lane: [0, 4]
      vehicles.2.gap: 4 * v + 3.5 + tau * v + 4.7 + 2
      # Where the ACC alone copes it needs neither a takeover request nor the emergency
      # source: only the stop counts here.
      limits.min_takeover_time: 0.0
      limits.min_emergency_time: 0.0
sampling: {method: grid}
report:
  maps:
    - {x: tau, y: v, facet: mu, limit: min_gap}
  worst: 12
