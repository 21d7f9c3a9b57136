# Parameters of the science node for the default scenario (ros_ws/scenarios/sun-synchronous.yaml,
# controller chao): what `leo sim` gives it (leo_bringup.runner.science_parameters;
# tests/test_install.py checks that they agree). Installed as share/leo_science/config/science.yaml:
#   ros_ws/install/lib/leo_science/science --ros-args --params-file ros_ws/install/share/leo_science/config/science.yaml
#   scripts/leo node science --ros-args --params-file src/leo_science/config/science.yaml
# Units as the names say (_s, _m_s, _deg, _km; states in m and m/s); `/**` applies them
# whatever the node's name or namespace.
/**:
  ros__parameters:
    # rclpy's own: run on /clock (the propagator's sim time)
    use_sim_time: true
    # scenario epoch, UTC (ROS time at t = 0); read-only
    epoch: '2000-01-01T00:00:00Z'
    # spacecraft names; the reference (its nadir is the target) and companions; read-only
    spacecraft: [ref, leo1, leo2, leo3]
    # name of the virtual reference; read-only
    reference: ref
    # scored |latitude| of the target [deg]; allowed range [0, 90]; read-only
    latitude_band_deg: 60.0
    # top of the atmosphere, where the target sits [km]; allowed range [0, 1000]; read-only
    toa_altitude_km: 30.0
    # the ideal array's rule; one of: gauss-legendre, chebyshev; read-only
    quadrature: gauss-legendre
    # surfaces scored; each item one of: plowed-field, grass, tropical-forest, savannah,
    # loam-soil, ocean, snow, lambertian, vegetation; read-only
    surfaces: [ocean, vegetation, snow]
    # complete steps processed together at most; allowed range [1, inf); writable while the node
    # runs
    batch_steps: 480
    # period of the flush of a partial batch [s, wall clock]; allowed range (0, inf); writable
    # while the node runs
    flush_period_s: 0.05
    # publish every n-th step (all steps enter the statistics); allowed range [1, inf); writable
    # while the node runs
    publish_every: 1
    # also publish /science/<sc>/line_of_sight every step; writable while the node runs
    line_of_sight: false
    # publish /science/in_band every step, not only on change; writable while the node runs
    in_band_every_step: false
    # publish /formation/markers every n-th step (0: never); the trails hold every step; allowed
    # range [0, inf); writable while the node runs
    markers_every: 30
    # compute the science in a worker process beside the node (leo_science.worker; the same
    # outputs), so that a one-process graph's executor keeps its core; read-only
    offload: false
