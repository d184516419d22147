# Hardware profile: the ROS parameters of our nodes in front of a real ros2_control stack
# (launch/puma560_hardware.launch.py's default params_file; docs/ros.md, "Swapping the
# simulator for ros2_control"). Names, types and ranges are graph/schema.py's, as in
# config/puma_fuzzy_ctc.yaml, whose defaults hold for everything not set here. What differs
# from the simulated run, and why:
#   - nothing moves until a person says so: the controller starts inactive (autostart:
#     false, configure_at_start: true: configured, subscribed, publishing no command);
#     `ros2 lifecycle set /controller activate` starts it;
#   - the reference starts where the arm is: an approach from the first measured pose to
#     the scenario's target (control/approach.py), not a step from the scenario's start;
#   - the controller runs below the controller manager's realtime priority (below).
# Sections are keyed /**/<node> so that they also apply in a namespace (namespace:=arm1).
/**/controller:
  ros__parameters:
    joints: [joint_1, joint_2, joint_3]
    mode: lyapunov             # pd | flc | lyapunov
    autostart: false           # never activates by itself: a person does (ros2 lifecycle set)
    configure_at_start: true   # ...from inactive: configured at start, one `activate` to go
    # driver angles -> model angles: q_model = sign * (q_driver - offset); torques * sign.
    # Identity for the mock and our plant; a real driver's zero and direction go here.
    joint_offsets: [0.0, 0.0, 0.0]
    joint_signs: [1.0, 1.0, 1.0]
    state_timeout: 0.1         # s without a valid joint_states -> the controller's stale hold
    # ros2_control_node runs its update loop (read, the effort controller, write) at
    # SCHED_FIFO priority 50 (its thread_priority default). At the same FIFO priority our
    # controller's threads (realtime_scope: process gives every thread, DDS ones included,
    # this priority) would not be preempted by that loop and could delay its 1 ms cycle on
    # a shared core; 40 keeps them above every normal task but always below the manager's
    # loop, which must write the hardware every cycle whatever our node is doing.
    thread_priority: 40
    lock_memory: false
    cpu_affinity: []           # or pin off the manager's CPU, e.g. [1] with its cpu_affinity: 0
    realtime_scope: process

/**/reference:
  ros__parameters:
    joints: [joint_1, joint_2, joint_3]
    scenario: step             # its target is the approach's goal; its start is not used
    approach: true             # from the first joint_states (control/approach.py)
    approach_acceleration: 1.0 # rad/s^2, every joint; cruise within half the speed limits

/**/recorder:
  ros__parameters:
    flush_period: 0.2
