# ROS 2 parameters of every node of puma_fuzzy_ctc (one file for all nodes):
#   ros2 run puma_fuzzy_ctc plant --ros-args --params-file config/puma_fuzzy_ctc.yaml
#   ros2 launch puma_fuzzy_ctc puma_fuzzy_ctc.launch.py
# Names, types and ranges are the schema in puma_fuzzy_ctc/graph/schema.py; floats need a
# decimal point. `puma-fuzzy-ctc run` adds its own overrides (mode, clock, scenario, bag).
# Sections are keyed /**/<node>, so they also apply to nodes moved into a namespace
# (--ros-args -r __ns:=/arm1); a plain `plant:` key would match /plant only. No /**
# section: rcl merges command-line -p values into a /** entry, and a later entry wins; a /**
# here before the node sections would make `--params-file <this> -p name:=value` lose to
# this file, one after them would override their values of its parameters.
/**/plant:
  ros__parameters:
    joints: [joint_1, joint_2, joint_3]
    clock: realtime            # realtime | lockstep
    rate_hz: 1000.0
    # substeps: RK4 steps per tick; default DEFAULT_SUBSTEPS of simulation/drive.py, the
    # offline simulation's too (docs/drive.md)
    engine: closed_form        # closed_form | mujoco (MuJoCo from urdf/puma560.urdf, docs/drive.md)
    parameter_set: armstrong1986
    uncertainty_seed: -1       # -1: nominal constants; else a seeded draw within the ranges
    initial_position: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    command_timeout: 0.02      # s; older command -> the drive brakes and holds (below)
    # safe reaction: G(q) + hold_kp (q_latched - q) - hold_kd q', clamped (docs/drive.md)
    hold_kp: [400.0, 700.0, 120.0]   # N m/rad
    hold_kd: [80.0, 140.0, 24.0]     # N m s/rad
    lockstep_timeout: 1.0      # s of wall time per step before the safe reaction
    # lockstep: run at most this many steps ahead of the recorder's progress
    # (recorder/progress), within the writers' 100 samples; 0: never wait (docs/bags.md)
    lockstep_pace_lead: 60
    lockstep_pace_timeout: 2.0 # s of wall time waiting for the recorder, then step anyway
    # drive: a drive with a watchdog (above); forward: ros2_control's effort controller
    # (last command for ever, no brake, zero on deactivation; docs/ros.md)
    command_semantics: drive
    torque_limits: [97.6, 186.4, 89.4]   # N m; the drive clamps every applied torque
    # hard stops, rad: model/limits.py's POSITION_LIMITS at full precision, Corke's PUMA-560
    # qlim in Armstrong's angles ([-160, 160], [-225, 45], [-45, 225] deg)
    position_lower_limits: [-2.792526803190927, -3.9269908169872414, -0.7853981633974483]
    position_upper_limits: [2.792526803190927, 0.7853981633974483, 3.9269908169872414]
    duration: 0.0              # simulated s; 0: run until stopped
    autostart: true            # start when start_min_subscribers are matched
    start_min_subscribers: 1   # the controller (the launcher asks for the recorder too)
    diagnostics_rate_hz: 10.0
    description_file: ""       # URDF on robot_description; "": urdf/puma560.urdf; none: off
    # realtime, as ros2_control_node names them (docs/ros.md, Realtime); applied at configure
    thread_priority: 50        # SCHED_FIFO priority; 0: off; refused -> one warning, carry on
    lock_memory: false         # mlockall
    cpu_affinity: []           # CPUs to run on; []: any
    realtime_scope: process    # process (every thread; measured better) | thread
    executor: events

/**/controller:
  ros__parameters:
    joints: [joint_1, joint_2, joint_3]
    mode: lyapunov             # pd | flc | lyapunov
    gains_file: ""             # tuner output; overrides gains.<mode>.* for its modes
    torque_limits: [97.6, 186.4, 89.4]
    model: armstrong1986
    gains:
      pd:
        kp: [100.0, 100.0, 100.0]
        kd: [20.0, 20.0, 20.0]
        ku: [1.0, 1.0, 1.0]
      flc:
        kp: [5.0, 5.0, 5.0]
        kd: [1.0, 1.0, 1.0]
        ku: [13.333333333333334, 13.333333333333334, 13.333333333333334]  # = default_gains
      lyapunov:
        kp: [5.0, 5.0, 5.0]
        kd: [1.0, 1.0, 1.0]
        ku: [13.333333333333334, 13.333333333333334, 13.333333333333334]  # = default_gains
    diagnostics_rate_hz: 1.0
    state_timeout: 0.1         # s without a valid /joint_states -> gravity hold G(q)
    hold_rate_hz: 20.0         # Hz; the hold repeated while stale (at least 10)
    max_state_age: 0.5         # s; a state stamped further from now is rejected
    # driver angles -> model angles: q_model = sign * (q_driver - offset); torques * sign
    joint_offsets: [0.0, 0.0, 0.0]
    joint_signs: [1.0, 1.0, 1.0]
    controller_state_rate_hz: 100.0   # ~/controller_state/* stream, stamp time; 0: off
    # realtime, as ros2_control_node names them (docs/ros.md, Realtime); applied at configure
    thread_priority: 50        # SCHED_FIFO priority; 0: off; refused -> one warning, carry on
    lock_memory: false         # mlockall
    cpu_affinity: []           # CPUs to run on; []: any
    realtime_scope: process    # process (every thread; measured better) | thread
    executor: events

/**/reference:
  ros__parameters:
    joints: [joint_1, joint_2, joint_3]
    scenario: step             # a name in config/scenarios.yaml; "" -> kind + values below
    scenario_file: ""
    kind: step
    start: [0.0, 0.0, 0.0]
    target: [1.0, -1.0, 1.0]       # joint 2 up: +q2 lowers the arm (model/limits.py)
    t_step: 0.0
    rate: [0.5, -0.5, 0.5]
    t_start: 0.0
    t_end: 2.0
    executor: events

/**/recorder:
  ros__parameters:
    flush_period: 0.2
    # lockstep: report the bag's progress every so many steps (recorder/progress), fewer
    # than the plant's lockstep_pace_lead; 0: no reports, the plant never waits
    progress_every: 20
