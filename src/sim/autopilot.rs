//! A simulated flight controller on a MAVLink link: it sends a recording's samples as one IMU
//! message kind at its stream rate, a `HEARTBEAT` every second, and answers
//! `MAV_CMD_SET_MESSAGE_INTERVAL` as it is told to (accept, refuse, or stay silent), for the
//! demo, `simulate --format mavlink` and the recorder's rate-request tests.
//!
//! Sans-I/O like the decoders: samples and the bytes it hears go in ([`Autopilot::sample`],
//! [`Autopilot::hear`]), frames come out ([`Autopilot::take`]); whoever runs it owns the clock
//! and the port.
//!
//! The rate model is an autopilot's: samples come at the sensor's rate, and a message interval
//! sends every `k`-th of them (`k` = sample rate / asked rate, rounded, at least 1), so asking
//! for more than the sensor's rate gives the sensor's rate; interval 0 restores the default
//! stream rate and -1 stops the message.

use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult, MavState, MavType, COMMAND_ACK_DATA,
    HEARTBEAT_DATA, HIGHRES_IMU_DATA, RAW_IMU_DATA, SCALED_IMU2_DATA, SCALED_IMU3_DATA,
    SCALED_IMU_DATA,
};
use nalgebra::Vector3;

use crate::wire::mavlink::frame::{head, Head};
use crate::wire::mavlink::{encode_v2, ImuMessage, MAX_FRAME};

/// How the autopilot answers a rate request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    /// `MAV_RESULT_ACCEPTED`, and the rate changes.
    Accept,
    /// `MAV_RESULT_DENIED`, and nothing changes.
    Refuse,
    /// No answer at all (an autopilot that ignores commands from this link).
    Silent,
}

/// What to send and how to behave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutopilotConfig {
    /// The IMU message sent.
    pub message: ImuMessage,
    /// The IMU index (`id` field, or `SCALED_IMU2`/`3`).
    pub imu_index: u8,
    /// Units of the message per count of the recording, accelerometer and gyroscope (1 for
    /// `RAW_IMU`, which carries counts).
    pub per_count: (f64, f64),
    /// The stream rate before any request, Hz; `None`: every sample.
    pub default_rate_hz: Option<f64>,
    pub answer: Answer,
    /// `MAV_AUTOPILOT_*` in its heartbeat.
    pub autopilot: MavAutopilot,
}

impl AutopilotConfig {
    /// `RAW_IMU` of counts from IMU 0, every sample, accepting requests: ArduPilot-like.
    pub fn raw_counts() -> Self {
        AutopilotConfig {
            message: ImuMessage::Raw,
            imu_index: 0,
            per_count: (1.0, 1.0),
            default_rate_hz: None,
            answer: Answer::Accept,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        }
    }
}

/// The simulated autopilot; see the module docs.
#[derive(Debug, Clone)]
pub struct Autopilot {
    cfg: AutopilotConfig,
    sample_rate_hz: f64,
    /// Send every `every`-th sample; 0: the message is off.
    every: usize,
    samples: usize,
    seq: u8,
    next_heartbeat_s: f64,
    heard: Vec<u8>,
    out: Vec<u8>,
    /// Every rate request heard: message id and interval in microseconds.
    pub requests: Vec<(u32, f32)>,
}

impl Autopilot {
    /// An autopilot whose sensor samples at `sample_rate_hz`.
    pub fn new(cfg: AutopilotConfig, sample_rate_hz: f64) -> Self {
        let mut a = Autopilot {
            cfg,
            sample_rate_hz,
            every: 1,
            samples: 0,
            seq: 0,
            next_heartbeat_s: 0.0,
            heard: Vec::new(),
            out: Vec::new(),
            requests: Vec::new(),
        };
        a.every = a.every_for(cfg.default_rate_hz);
        a
    }

    fn every_for(&self, rate_hz: Option<f64>) -> usize {
        match rate_hz {
            Some(r) if r > 0.0 => ((self.sample_rate_hz / r).round() as usize).max(1),
            _ => 1,
        }
    }

    /// The message's rate now, Hz (0 when off).
    pub fn rate_hz(&self) -> f64 {
        if self.every == 0 {
            0.0
        } else {
            self.sample_rate_hz / self.every as f64
        }
    }

    fn send(&mut self, msg: &MavMessage) {
        self.out.extend(encode_v2(msg, self.seq));
        self.seq = self.seq.wrapping_add(1);
    }

    /// The sensor's sample at `t_s` (seconds since boot): sent when the rate says so, after a
    /// heartbeat when one is due.
    pub fn sample(&mut self, t_s: f64, acc: &Vector3<f64>, gyr: &Vector3<f64>, temp_c: f64) {
        if t_s >= self.next_heartbeat_s {
            self.next_heartbeat_s = t_s + 1.0;
            self.send(&heartbeat(self.cfg.autopilot));
        }
        let due = self.every > 0 && self.samples.is_multiple_of(self.every);
        self.samples += 1;
        if due {
            let (a, g) = self.cfg.per_count;
            let msg = imu_message(&self.cfg, t_s, &(acc * a), &(gyr * g), temp_c);
            self.send(&msg);
        }
    }

    /// Bytes the autopilot received from the link; rate requests addressed to it are answered.
    pub fn hear(&mut self, bytes: &[u8]) {
        self.heard.extend_from_slice(bytes);
        loop {
            match head(&self.heard) {
                Head::Wait => break,
                Head::Skip | Head::Bad => {
                    self.heard.remove(0);
                }
                Head::Other(n) => {
                    self.heard.drain(..n);
                }
                Head::Frame { len, msg, .. } => {
                    self.heard.drain(..len);
                    if let Some(MavMessage::COMMAND_LONG(c)) = msg.as_deref() {
                        if c.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL && c.target_system == 1
                        {
                            self.rate_request(c.param1, c.param2);
                        }
                    }
                }
            }
        }
        // Never more than a frame waits for its end.
        if self.heard.len() > 2 * MAX_FRAME {
            self.heard.clear();
        }
    }

    fn rate_request(&mut self, id: f32, interval_us: f32) {
        self.requests.push((id as u32, interval_us));
        let ours = self.cfg.message.message_id(self.cfg.imu_index) == Some(id as u32);
        let result = match self.cfg.answer {
            Answer::Silent => return,
            Answer::Refuse => MavResult::MAV_RESULT_DENIED,
            Answer::Accept if !ours => MavResult::MAV_RESULT_UNSUPPORTED,
            Answer::Accept => {
                self.every = if interval_us < 0.0 {
                    0
                } else if interval_us == 0.0 {
                    self.every_for(self.cfg.default_rate_hz)
                } else {
                    self.every_for(Some(1e6 / f64::from(interval_us)))
                };
                MavResult::MAV_RESULT_ACCEPTED
            }
        };
        self.send(&MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            result,
            ..COMMAND_ACK_DATA::default()
        }));
    }

    /// The bytes to send now.
    pub fn take(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.out)
    }
}

/// An autopilot's heartbeat.
pub fn heartbeat(autopilot: MavAutopilot) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_STANDBY,
        mavlink_version: 3,
    })
}

/// Saturate to the int16 the integer messages carry.
fn i16_of(v: f64) -> i16 {
    v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

/// One sample as `cfg`'s IMU message, in its units already.
pub fn imu_message(
    cfg: &AutopilotConfig,
    t_s: f64,
    acc: &Vector3<f64>,
    gyr: &Vector3<f64>,
    temp_c: f64,
) -> MavMessage {
    let [ax, ay, az] = [acc.x, acc.y, acc.z].map(i16_of);
    let [gx, gy, gz] = [gyr.x, gyr.y, gyr.z].map(i16_of);
    let cdeg = i16_of(temp_c * 100.0);
    let ms = (t_s * 1e3).round() as u32;
    match (cfg.message, cfg.imu_index) {
        (ImuMessage::Raw, id) => MavMessage::RAW_IMU(RAW_IMU_DATA {
            time_usec: (t_s * 1e6).round() as u64,
            xacc: ax,
            yacc: ay,
            zacc: az,
            xgyro: gx,
            ygyro: gy,
            zgyro: gz,
            id,
            temperature: cdeg,
            ..RAW_IMU_DATA::default()
        }),
        (ImuMessage::Highres, id) => MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
            time_usec: (t_s * 1e6).round() as u64,
            xacc: acc.x as f32,
            yacc: acc.y as f32,
            zacc: acc.z as f32,
            xgyro: gyr.x as f32,
            ygyro: gyr.y as f32,
            zgyro: gyr.z as f32,
            temperature: temp_c as f32,
            fields_updated: mavlink::dialects::common::HighresImuUpdatedFlags::all(),
            id,
            ..HIGHRES_IMU_DATA::default()
        }),
        (ImuMessage::Scaled, 1) => MavMessage::SCALED_IMU2(SCALED_IMU2_DATA {
            time_boot_ms: ms,
            xacc: ax,
            yacc: ay,
            zacc: az,
            xgyro: gx,
            ygyro: gy,
            zgyro: gz,
            temperature: cdeg,
            ..SCALED_IMU2_DATA::default()
        }),
        (ImuMessage::Scaled, 2) => MavMessage::SCALED_IMU3(SCALED_IMU3_DATA {
            time_boot_ms: ms,
            xacc: ax,
            yacc: ay,
            zacc: az,
            xgyro: gx,
            ygyro: gy,
            zgyro: gz,
            temperature: cdeg,
            ..SCALED_IMU3_DATA::default()
        }),
        (ImuMessage::Scaled, _) => MavMessage::SCALED_IMU(SCALED_IMU_DATA {
            time_boot_ms: ms,
            xacc: ax,
            yacc: ay,
            zacc: az,
            xgyro: gx,
            ygyro: gy,
            zgyro: gz,
            temperature: cdeg,
            ..SCALED_IMU_DATA::default()
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::mavlink::{LinkEvent, MavlinkConfig, MavlinkDecoder};
    use crate::wire::Decoder;
    use mavlink::dialects::common::COMMAND_LONG_DATA;

    fn request(interval_us: f32, id: u32) -> Vec<u8> {
        encode_v2(
            &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: id as f32,
                param2: interval_us,
                command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                target_system: 1,
                target_component: 1,
                ..COMMAND_LONG_DATA::default()
            }),
            0,
        )
    }

    /// Run `n` samples at 200 Hz; what a decoder makes of the bytes.
    fn run(a: &mut Autopilot, n: usize, d: &mut MavlinkDecoder) -> usize {
        let mut out = Vec::new();
        for i in 0..n {
            a.sample(
                i as f64 / 200.0,
                &Vector3::new(1.0, 2.0, 3.0),
                &Vector3::zeros(),
                25.0,
            );
        }
        d.feed(&a.take(), &mut out);
        out.len()
    }

    #[test]
    fn the_rate_follows_accepted_requests_only() {
        let cfg = AutopilotConfig {
            default_rate_hz: Some(50.0),
            ..AutopilotConfig::raw_counts()
        };
        let mut a = Autopilot::new(cfg, 200.0);
        let mut d = MavlinkDecoder::new(MavlinkConfig::default());
        assert_eq!(run(&mut a, 200, &mut d), 50);
        a.hear(&request(10_000.0, 27));
        assert_eq!(run(&mut a, 200, &mut d), 100, "100 Hz asked");
        let events = d.link_events();
        assert!(events.iter().any(|e| matches!(
            e,
            LinkEvent::CommandAck {
                result: MavResult::MAV_RESULT_ACCEPTED,
                ..
            }
        )));
        assert!(events
            .iter()
            .any(|e| matches!(e, LinkEvent::Heartbeat { .. })));
        a.hear(&request(0.0, 27));
        assert_eq!(a.rate_hz(), 50.0, "the default again");
        a.hear(&request(-1.0, 27));
        assert_eq!(run(&mut a, 200, &mut d), 0, "off");

        for (answer, result) in [
            (Answer::Refuse, Some(MavResult::MAV_RESULT_DENIED)),
            (Answer::Silent, None),
        ] {
            let mut a = Autopilot::new(AutopilotConfig { answer, ..cfg }, 200.0);
            let mut d = MavlinkDecoder::new(MavlinkConfig::default());
            a.hear(&request(5_000.0, 27));
            assert_eq!(run(&mut a, 200, &mut d), 50, "{answer:?}: unchanged");
            let acks: Vec<MavResult> = d
                .link_events()
                .into_iter()
                .filter_map(|e| match e {
                    LinkEvent::CommandAck { result, .. } => Some(result),
                    _ => None,
                })
                .collect();
            assert_eq!(acks, result.into_iter().collect::<Vec<_>>());
        }
    }
}
