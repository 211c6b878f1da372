//! What a MAVLink link says besides samples ([`LinkEvent`]), for the recorder's rate request.
//! Depends only on the frame's sender and the message kinds.

use mavlink::dialects::common::{MavAutopilot, MavCmd, MavResult, MavType};

use super::frame::Origin;
use super::kind::ImuMessage;

/// What the link said besides samples.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkEvent {
    /// A `HEARTBEAT`: a system on the link and what it is.
    Heartbeat {
        from: Origin,
        autopilot: MavAutopilot,
        mav_type: MavType,
    },
    /// A `COMMAND_ACK`: the answer to a command.
    CommandAck {
        from: Origin,
        command: MavCmd,
        result: MavResult,
    },
    /// The first message of another IMU kind for the IMU followed (which is not taken).
    AlsoArrives {
        kind: ImuMessage,
        followed: ImuMessage,
    },
}
