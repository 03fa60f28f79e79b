# From idl/spikeservo/msg/EpisodeStatus.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::EpisodeStatus_.
uint8 EVENT_STARTED=1
uint8 EVENT_FINISHED=2
uint8 OUTCOME_NONE=0
uint8 OUTCOME_COMPLETED=1
uint8 OUTCOME_CRASHED=2
uint8 OUTCOME_OUT_OF_BOUNDS=3
uint8 OUTCOME_ABORTED=4
uint8 OUTCOME_REJECTED=5
uint8 OUTCOME_SOURCE_LOST=6

uint32 episode_id
uint64 seed
uint8 event
uint8 outcome
string<=256 reason
uint32 steps_completed
uint32 missed_deadlines
uint32 rejected_commands
float64 sim_time_s
float64 wall_time_s
float64 physics_time_s
Vector3 final_p_w
Vector3 final_v_w
