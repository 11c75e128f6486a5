name: cut_out_stopped_car
description: >
  Beyond ACC's authority: following at 72 km/h, the lead changes lanes at t = 4 s and reveals a
  stopped car 35 m ahead. Stopping needs ~6 m/s^2, more than ACC's 3.5 m/s^2 envelope: the ACC
  raises its takeover request and the emergency brake (source EMERGENCY) brakes harder and
  stops the car before it. Without the emergency brake this scenario collides (tested).
duration: 12.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 20.0}
vehicles:
  - id: 1
    gap: 39.5
    speed: [[0, 20.0], [12, 20.0]]
    in_lane: [0.0, 4.0]
  - id: 2                       # stopped: 35 m ahead when revealed at t = 4 s
    gap: 115.0
    speed: [[0, 0.0], [12, 0.0]]
acc: {enabled: true, set_speed: 20.0, time_gap: 1.8}
emergency: {enabled: true}
limits:
  min_gap: 0.5                  # [m]
  min_takeover_time: 0.5        # [s] ACC must say it cannot
  min_emergency_time: 0.5       # [s] and the emergency brake must act
