name: lead_lost
description: >
  A lead the radar loses. Following a lead at 80 km/h (set speed 100 km/h, 1.8 s gap), the
  radar loses it for 3 s at t = 10 s (it leaves the field of view on a curve; the lead is still
  there, at the same speed): the ACC coasts the track for 0.5 s, then does not accelerate for
  3 s (lost_hold_time: no drive torque, the car coasts on its road loads) instead of speeding up
  towards a car it cannot see, and takes the lead again when it reappears. At t = 25 s the lead
  takes an exit: the target is lost for good; the ACC neither brakes on the coasted track nor
  accelerates at once, and after the 3 s resumes set-speed control to 100 km/h.
duration: 45.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 22.22}
vehicles:
  - id: 1
    gap: 43.5
    speed: [[0, 22.22], [45, 22.22]]
    in_lane: [0, 25]
    radar_hidden: [[10, 13]]
acc: {enabled: true, set_speed: 27.78, time_gap: 1.8}
limits:
  min_time_gap: 1.7             # [s] the lead the radar cannot see is not closed up on
  max_decel: 1.0                # [m/s^2] no hard braking: not on the coasted track, not on reacquiring
  max_envelope_decel_ratio: 1.0
  max_envelope_jerk_ratio: 1.0
  max_gap_error: 1.0            # [m] steady following after the lead came back
  max_speed_error: 0.5          # [m/s] steady following, then steady cruise at the set speed
  min_end_speed: 27.28          # [m/s] set speed - 0.5: set-speed control resumed
  max_takeover_time: 0.0        # [s]
