"""rclpy nodes of leo_science (the topics are documented in ``src/leo_science/TOPICS.md``).

Topic names are relative (``science/...``): a node's namespace moves them; without one they
resolve to ``/science/...`` (``leo_dynamics.nodes.absolute``).
"""

#: Frame of the BRDF-frame vectors and angles (Sec. 2, Fig. 1; see leo_science.geometry).
BRDF_FRAME = 'brdf'
#: Frame id of the target's geocentric latitude/longitude message.
GEOCENTRIC_FRAME = 'geocentric'
#: Per-step flags of the companions' views.
IN_BAND_TOPIC = 'science/in_band'
#: The target's latitude, longitude and Sun zenith (sensor_msgs/JointState, rad;
#: leo_science.records.TARGET_NAMES).
TARGET_TOPIC = 'science/target'
#: Every companion's view zenith and azimuth and the Sun zenith (sensor_msgs/JointState, rad;
#: leo_science.records.angle_names).
ANGLES_TOPIC = 'science/angles'
#: Every surface's fluxes [W/m^2] and relative errors on the steps that count
#: (sensor_msgs/JointState; leo_science.records.flux_names).
FLUX_TOPIC = 'science/flux'


def line_of_sight_topic(sc: str) -> str:
    return f'science/{sc}/line_of_sight'
