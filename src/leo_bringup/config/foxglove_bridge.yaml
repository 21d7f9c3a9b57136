# Parameters of the Foxglove bridge (leo_bringup.foxglove_bridge: every topic of the graph
# live over Foxglove's WebSocket protocol), its defaults (tests/test_install.py checks that
# they agree). Installed as share/leo_bringup/config/foxglove_bridge.yaml; beside a replay:
#   scripts/leo bag play runs/demo/run.mcap --rate 100 --domain-id 7 &
#   ROS_DOMAIN_ID=7 scripts/leo node foxglove_bridge --ros-args --params-file src/leo_bringup/config/foxglove_bridge.yaml
# `/**` applies them whatever the node's name or namespace.
/**:
  ros__parameters:
    # WebSocket port (0: a free one); allowed range [0, 65535]; read-only
    port: 8765
    # interface to listen on (0.0.0.0: every interface); read-only
    host: 127.0.0.1
    # topics to serve ('': every topic the graph shows); read-only
    topics: ['']
    # how often the graph is looked at for new topics [s, wall clock]; allowed range (0, inf);
    # writable while the node runs
    discover_period_s: 0.5
