"""TEMPORARY re-export shim: the names of the old ``nodes/conversions.py``, now in contract/
(topics, clock, fields, flow, qos intents, validation) and nodes/ (messages.py, qos.py).

Kept only so that the files being rewritten in parallel (vehicle_node.py, launcher.py, tests and
scripts not yet switched) keep working; import the new modules instead. Delete this file once
nothing imports it (``grep -rn nodes.conversions``).
"""

from pitch_sim_pkg.contract.clock import (  # noqa: F401
    STEP_NS, STEP_S, every_steps, stamp_from_step, stamp_to_s, step_of_stamped_cdr)
from pitch_sim_pkg.contract.fields import (  # noqa: F401
    BRAKE_FIELDS, HEALTH_FIELDS, PARAM_FIELDS, STALE_BRAKE, STALE_ROAD, STEPPER_FIELDS,
    vehicle_state_fields)
from pitch_sim_pkg.contract.flow import (  # noqa: F401
    PROGRESS_EVERY_STEPS, PROGRESS_RESEND_S, check_lockstep_periods, span_depth)
from pitch_sim_pkg.contract.qos import BATCH_HISTORY_S, EVENT_DEPTH, STREAM_DEPTH  # noqa: F401
from pitch_sim_pkg.contract.topics import (  # noqa: F401
    BRAKE_DEMAND_SERVICE, BRAKE_DEMAND_TOPIC, BRAKE_TOPIC, CLOCK_TOPIC, GRAPH_TOPICS,
    METRICS_TOPIC, PITCH_TOPIC, PROGRESS_TOPIC, ROAD_COVERAGE_MARGIN_M, ROAD_TOPIC, STATE_BATCH_TOPIC,
    STATE_TOPIC)
from pitch_sim_pkg.contract.validate import (  # noqa: F401
    check_brake_command, check_road_join, check_road_segment, first_nonfinite)
from pitch_sim_pkg.core.params import ParameterError  # noqa: F401
from pitch_sim_pkg.nodes.messages import (  # noqa: F401
    actuation_from_command, brake_command_fields, fill_brake_command, fill_ride_statistics,
    fill_road_segment, make_pitch_filler, make_state_filler, prepare_state_msg, road_from_segments)
from pitch_sim_pkg.nodes.qos import control_qos, latched_qos, stream_qos  # noqa: F401
