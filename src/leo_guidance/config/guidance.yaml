# Parameters of the guidance node for the default scenario (ros_ws/scenarios/sun-synchronous.yaml,
# controller chao): what `leo sim` gives it (leo_bringup.runner.guidance_parameters;
# tests/test_install.py checks that they agree). Installed as share/leo_guidance/config/guidance.yaml:
#   ros_ws/install/lib/leo_guidance/guidance --ros-args --params-file ros_ws/install/share/leo_guidance/config/guidance.yaml
#   scripts/leo node guidance --ros-args --params-file src/leo_guidance/config/guidance.yaml
# Units as the names say (_s, _m_s, _deg, _km; states in m and m/s); `/**` applies them
# whatever the node's name or namespace.
/**:
  ros__parameters:
    # rclpy's own: run on /clock (the propagator's sim time)
    use_sim_time: true
    # registered controller name, or a sequence a,b (leo controllers lists them); read-only
    controller: chao
    # controller parameters as a JSON object; read-only
    controller_params: '{}'
    # published spacecraft; read-only
    spacecraft: [ref, leo1, leo2, leo3]
    # spacecraft the controller may command ('': none); read-only
    maneuverable: [leo1, leo2, leo3]
    # scenario epoch, UTC; read-only
    epoch: '2000-01-01T00:00:00Z'
    # state publication step [s]; allowed range (0, inf); read-only
    output_step_s: 60.0
    # length of the run [s]; allowed range (0, inf); read-only
    duration_s: 86400.0
    # Earth model of the run; one of: jgm2, egm2008, wgs84; read-only
    earth: jgm2
    # zonal harmonics of the run: 0 = two-body, 2..6 = J2..Jn; one of: 0, 2, 3, 4, 5, 6; read-only
    zonal_degree: 2
    # atmosphere model of the run ('': no drag); one of: '', exponential; read-only
    drag_model: ''
    # integrator tolerance of the run, 0 for the library default; allowed range [0, 1); read-only
    rtol: 0.0
    # N x 6 initial states in eci, row-major, in spacecraft order (one number: not given) [m,
    # m/s]; each item in range (-inf, inf); read-only
    initial_states: [-1370991.080328503, -213519.44928535598, 7474817.732950284, -1113.2058925686274,
      7149.519896459141, 0.04891164678832381, -1201316.9736781362, -874836.5639474931,
      7471191.072841798, -1828.5196480311247, 6983.41682523752, 192.57346317755577,
      -1033389.7806745591, -1260528.6345531158, 7465506.041306383, -2263.5906876912004,
      6826.897745735849, 306.11061062099066, -805297.0495969865, -1635344.9949594017,
      7457294.363616847, -2727.1888268331395, 6613.229708242417, 414.52414942898145]
    # N x 6 designed states at the epoch in eci, row-major, in spacecraft order (one number: not
    # given) [m, m/s]; each item in range (-inf, inf); read-only
    designed_states: [-1370991.080328503, -213519.44928535598, 7474817.732950284, -1113.2058925686274,
      7149.519896459141, 0.04891164678832381, -1201316.9736781362, -874836.5639474931,
      7471191.072841798, -1828.5196480311247, 6983.41682523752, 192.57346317755577,
      -1033389.7806745591, -1260528.6345531158, 7465506.041306383, -2263.5906876912004,
      6826.897745735849, 306.11061062099066, -805297.0495969865, -1635344.9949594017,
      7457294.363616847, -2727.1888268331395, 6613.229708242417, 414.52414942898145]
