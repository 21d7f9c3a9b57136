# Parameters of the markers node (leo_bringup.markers_node: /formation/markers,
# visualization_msgs/MarkerArray in ref/rtn for Foxglove's 3-D panel), its defaults
# (tests/test_install.py checks that they agree). Installed as share/leo_bringup/config/markers.yaml:
#   ros_ws/install/lib/leo_bringup/markers --ros-args --params-file ros_ws/install/share/leo_bringup/config/markers.yaml
#   scripts/leo node markers --ros-args --params-file src/leo_bringup/config/markers.yaml
# Lengths in m, times in s; `/**` applies them whatever the node's name or namespace.
/**:
  ros__parameters:
    # rclpy's own: run on /clock (the propagator's sim time)
    use_sim_time: true
    # spacecraft drawn, the reference included; read-only
    spacecraft: [ref, leo1, leo2, leo3]
    # the reference, whose RTN frame everything is drawn in; read-only
    reference: ref
    # Earth model: radius of the target, mu; one of: jgm2, egm2008, wgs84; read-only
    earth: jgm2
    # altitude of the target (top of the atmosphere) [km]; allowed range [0, 1000]; writable while
    # the node runs
    toa_altitude_km: 30.0
    # trail length; 0: one orbit of the reference [s]; allowed range [0, inf); writable while the
    # node runs
    trail_s: 0.0
    # spacecraft sphere diameter [m]; allowed range (0, inf); writable while the node runs
    sphere_m: 200.0
    # trail and line-of-sight width [m]; allowed range (0, inf); writable while the node runs
    line_m: 20.0
    # publish every n-th complete sample; allowed range [1, inf); writable while the node runs
    publish_every: 1
