name: visitors
description: >
  The visitor test's and benchmark's drive (120 s): the ACC follows a lead at 54 km/h that brakes
  at about 2 m/s^2 to 18 km/h, holds that, and speeds up again, every 15 s, so that the brake
  works all through the visits (tests/test_visitors.py, benchmarks/bench_visitors.py).
duration: 120.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 15.0}
vehicles:
  - id: 1
    gap: 30.5
    speed: [[0, 15.0], [3, 15.0], [8, 5.0], [11, 5.0], [15, 15.0], [18, 15.0], [23, 5.0],
            [26, 5.0], [30, 15.0], [33, 15.0], [38, 5.0], [41, 5.0], [45, 15.0], [48, 15.0],
            [53, 5.0], [56, 5.0], [60, 15.0], [63, 15.0], [68, 5.0], [71, 5.0], [75, 15.0],
            [78, 15.0], [83, 5.0], [86, 5.0], [90, 15.0], [93, 15.0], [98, 5.0], [101, 5.0],
            [105, 15.0], [108, 15.0], [113, 5.0], [120, 5.0]]
acc: {enabled: true, set_speed: 20.0, time_gap: 1.8}
