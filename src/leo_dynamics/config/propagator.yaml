# Parameters of the propagator node for the default scenario (ros_ws/scenarios/sun-synchronous.yaml,
# controller chao): what `leo sim` gives it (leo_bringup.runner.propagator_parameters;
# tests/test_install.py checks that they agree). Installed as share/leo_dynamics/config/propagator.yaml:
#   ros_ws/install/lib/leo_dynamics/propagator --ros-args --params-file ros_ws/install/share/leo_dynamics/config/propagator.yaml
#   scripts/leo node propagator --ros-args --params-file src/leo_dynamics/config/propagator.yaml
# Units as the names say (_s, _m_s, _deg, _km; states in m and m/s); `/**` applies them
# whatever the node's name or namespace.
# Started with the guidance and science nodes from their files, the propagator starts
# stepping once both subscribe to every state topic (expected_subscribers: 2). On its own:
#   -p expected_subscribers:=0 -p "controllers:=['']"   (no reader, no controller to wait for)
/**:
  ros__parameters:
    # published spacecraft, in state order; read-only
    spacecraft: [ref, leo1, leo2, leo3]
    # spacecraft that accept burns ('': none); read-only
    maneuverable: [leo1, leo2, leo3]
    # scenario epoch, UTC (ROS time at t = 0); read-only
    epoch: '2000-01-01T00:00:00Z'
    # state publication step [s]; allowed range (0, inf); read-only
    output_step_s: 60.0
    # length of the run [s]; allowed range (0, inf); read-only
    duration_s: 86400.0
    # controllers whose planning horizon the propagator waits for ('': none); read-only
    controllers: [chao]
    # longest wait for a controller [s, wall clock]; allowed range (0, inf); writable while the
    # node runs
    controller_timeout_s: 30.0
    # largest accepted |dv| of one burn [m/s]; allowed range (0, inf); writable while the node
    # runs
    max_dv_m_s: 50.0
    # output steps integrated per call when unconstrained; allowed range [1, inf); writable while
    # the node runs
    batch_steps: 128
    # N x 6 initial states in eci, row-major (used when no propagator is injected) [m, m/s]; each
    # item in range (-inf, inf); read-only
    initial_states: [-1370991.080328503, -213519.44928535598, 7474817.732950284, -1113.2058925686274,
      7149.519896459141, 0.04891164678832381, -1201316.9736781362, -874836.5639474931,
      7471191.072841798, -1828.5196480311247, 6983.41682523752, 192.57346317755577,
      -1033389.7806745591, -1260528.6345531158, 7465506.041306383, -2263.5906876912004,
      6826.897745735849, 306.11061062099066, -805297.0495969865, -1635344.9949594017,
      7457294.363616847, -2727.1888268331395, 6613.229708242417, 414.52414942898145]
    # Earth model; one of: jgm2, egm2008, wgs84; read-only
    earth: jgm2
    # zonal harmonics: 0 = two-body, 2..6 = J2..Jn; one of: 0, 2, 3, 4, 5, 6; read-only
    zonal_degree: 2
    # atmosphere model ('': no drag); one of: '', exponential; read-only
    drag_model: ''
    # integrator tolerance, 0 for the library default; allowed range [0, 1); read-only
    rtol: 0.0
    # m / (Cd A) per spacecraft, <= 0 for no drag [kg/m^2]; each item in range [-inf, inf];
    # read-only
    ballistic_coefficients: [0.0, 0.0, 0.0, 0.0]
    # spacecraft whose RTN frame the relative states are given in ('': no relative states);
    # read-only
    relative_to: ref
    # start by itself once every state topic has expected_subscribers matched subscribers
    # (multi-process runs); writable while the node runs
    autostart: true
    # matched subscribers each state topic needs before autostart; allowed range [0, inf);
    # writable while the node runs
    expected_subscribers: 2
    # matched subscribers every other published topic (/clock, burns, status) needs before
    # autostart: 1 when a recorder runs, so that it hears the run from its first message; allowed
    # range [0, inf); writable while the node runs
    expected_recorders: 0
    # nodes (their progress reports) the propagator may not run more than max_lead_steps samples
    # ahead of (flow control; '': none); read-only
    followers: ['']
    # samples the propagator may run ahead of its slowest follower; allowed range [1, inf);
    # writable while the node runs
    max_lead_steps: 960
    # longest wait for those subscribers before the run fails [s, wall clock]; allowed range (0,
    # inf); writable while the node runs
    startup_timeout_s: 60.0
