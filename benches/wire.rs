//! Decoder throughput for each wire format, against the serial line rate.
//!
//! Run with `cargo bench --bench wire`. Each case decodes a few MB of realistic input (integer
//! count lines as sketches print them, float lines with a timestamp, WitMotion pairs alone and
//! with the angle and magnetometer frames a default device also sends), fed in chunks the size
//! of a serial read and of a file read. The best of several runs is printed, in MB/s and
//! samples/s, and as a multiple of a 921,600-baud link (92,160 bytes/s with 8N1 framing), which
//! is the margin the recorder thread has.

use std::hint::black_box;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use imu_dumper::wire::mavlink::{encode_v2, MavlinkConfig, MavlinkDecoder};
use imu_dumper::wire::{
    decoder, encode_witmotion_frame, encode_witmotion_pair, AutoConfig, Decoder, TextConfig,
    TimeUnit, WireConfigError, WireFormat, WireSample, WitmotionConfig,
};

/// Bytes per second of a 921,600-baud link: 10 bits per byte with start and stop bits.
const LINE_RATE_BYTES_PER_S: f64 = 92_160.0;
/// Input size per case.
const TARGET_BYTES: usize = 8 << 20;
/// Runs per case; the best is reported, as the least disturbed by the rest of the machine.
const RUNS: usize = 7;
/// Chunk sizes fed per `feed` call: a small serial read and a large file read.
const CHUNKS: [usize; 2] = [256, 64 * 1024];

/// A small seeded generator, so every run decodes the same bytes.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Roughly uniform in `-spread..=spread` around `center`, clamped to i16.
    fn around(&mut self, center: i32, spread: i32) -> i16 {
        let span = (2 * spread + 1) as u64;
        let v = center + (self.next() % span) as i32 - spread;
        v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16
    }
}

/// A still-ish MPU-style reading in counts: gravity mostly on z, small rates.
fn counts(rng: &mut XorShift) -> ([i16; 3], [i16; 3]) {
    (
        [
            rng.around(-1234, 300),
            rng.around(120, 300),
            rng.around(16384, 300),
        ],
        [rng.around(12, 40), rng.around(-5, 40), rng.around(3, 40)],
    )
}

/// Lines like `12345,-1234,16384,12,-5,3`.
fn text_counts(rng: &mut XorShift) -> Vec<u8> {
    let mut s = Vec::with_capacity(TARGET_BYTES + 64);
    while s.len() < TARGET_BYTES {
        let (acc, gyr) = counts(rng);
        let line = format!(
            "{},{},{},{},{},{}\r\n",
            acc[0], acc[1], acc[2], gyr[0], gyr[1], gyr[2]
        );
        s.extend_from_slice(line.as_bytes());
    }
    s
}

/// Lines like `123456,0.0123,-0.9981,9.8012,0.0012,-0.0034,0.0101,36.52` (ms, SI, degC).
fn text_floats(rng: &mut XorShift) -> Vec<u8> {
    let mut s = Vec::with_capacity(TARGET_BYTES + 128);
    let mut t_ms = 100_000u64;
    while s.len() < TARGET_BYTES {
        let (acc, gyr) = counts(rng);
        let scale = 9.80665 / 2048.0;
        let line = format!(
            "{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.2}\n",
            t_ms,
            f64::from(acc[0]) * scale,
            f64::from(acc[1]) * scale,
            f64::from(acc[2]) * scale,
            f64::from(gyr[0]) * 1e-3,
            f64::from(gyr[1]) * 1e-3,
            f64::from(gyr[2]) * 1e-3,
            36.0 + f64::from(rng.around(0, 100)) / 100.0,
        );
        s.extend_from_slice(line.as_bytes());
        t_ms += 5;
    }
    s
}

/// WitMotion 0x51/0x52 pairs only.
fn witmotion_pairs(rng: &mut XorShift) -> Vec<u8> {
    let mut s = Vec::with_capacity(TARGET_BYTES + 64);
    while s.len() < TARGET_BYTES {
        let (acc, gyr) = counts(rng);
        s.extend_from_slice(&encode_witmotion_pair(acc, gyr, rng.around(2500, 50)));
    }
    s
}

/// A default WitMotion stream: 0x51, 0x52, 0x53 angle, 0x54 magnetometer per sample.
fn witmotion_full(rng: &mut XorShift) -> Vec<u8> {
    let mut s = Vec::with_capacity(TARGET_BYTES + 64);
    while s.len() < TARGET_BYTES {
        let (acc, gyr) = counts(rng);
        s.extend_from_slice(&encode_witmotion_pair(acc, gyr, rng.around(2500, 50)));
        let angle = [
            rng.around(0, 500),
            rng.around(0, 500),
            rng.around(9000, 500),
            0,
        ];
        s.extend_from_slice(&encode_witmotion_frame(0x53, angle));
        let mag = [
            rng.around(300, 50),
            rng.around(-200, 50),
            rng.around(900, 50),
            0,
        ];
        s.extend_from_slice(&encode_witmotion_frame(0x54, mag));
    }
    s
}

/// Decode `input` in `chunk`-byte feeds `RUNS` times; (best time, samples decoded).
fn measure(format: &WireFormat, input: &[u8], chunk: usize) -> (Duration, u64) {
    measure_with(&|| decoder(format), input, chunk)
}

/// [`measure`] with any decoder `make` builds.
fn measure_with(
    make: &dyn Fn() -> Box<dyn Decoder>,
    input: &[u8],
    chunk: usize,
) -> (Duration, u64) {
    let mut best = Duration::MAX;
    let mut samples = 0;
    let mut out: Vec<WireSample> = Vec::with_capacity(chunk);
    for _ in 0..RUNS {
        let mut d: Box<dyn Decoder> = make();
        let start = Instant::now();
        for piece in input.chunks(chunk) {
            d.feed(black_box(piece), &mut out);
            // The recorder drains the samples after every read; so does the bench.
            black_box(&out);
            out.clear();
        }
        best = best.min(start.elapsed());
        samples = d.stats().samples;
    }
    (best, samples)
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Print the table; `Ok(false)` if a case decoded fewer samples than it holds.
fn run() -> Result<bool, WireConfigError> {
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let ints = TextConfig::parse("ax,ay,az,gx,gy,gz", TimeUnit::S)?;
    let floats = TextConfig::parse("t,ax,ay,az,gx,gy,gz,temp", TimeUnit::Ms)?;
    let auto = |text: &TextConfig| WireFormat::Auto(AutoConfig::new(text.clone()));
    let counts = text_counts(&mut rng);
    let pairs = witmotion_pairs(&mut rng);
    let cases: Vec<(&str, WireFormat, Vec<u8>)> = vec![
        (
            "text counts",
            WireFormat::Text(ints.clone()),
            counts.clone(),
        ),
        (
            "text t+floats",
            WireFormat::Text(floats),
            text_floats(&mut rng),
        ),
        (
            "witmotion pairs",
            WireFormat::Witmotion(WitmotionConfig::default()),
            pairs.clone(),
        ),
        (
            "witmotion 51-54",
            WireFormat::Witmotion(WitmotionConfig::default()),
            witmotion_full(&mut rng),
        ),
        // `--format auto` on the same bytes: the sniffer's cost comes once, at the start.
        ("auto text counts", auto(&ints), counts),
        ("auto witmotion", auto(&ints), pairs),
    ];
    println!(
        "{:<16} {:>7} {:>9} {:>10} {:>14} {:>11}",
        "format", "chunk", "MB", "MB/s", "samples/s", "x 921600bd"
    );
    let mut complete = true;
    // MAVLink (not a --format yet): RAW_IMU frames as a 1 kHz autopilot stream sends them, with
    // an ATTITUDE frame (another message, skipped) after every tenth.
    let (mavlink, mavlink_frames) = mavlink_raw_imu(&mut rng);
    for chunk in CHUNKS {
        let make =
            || -> Box<dyn Decoder> { Box::new(MavlinkDecoder::new(MavlinkConfig::default())) };
        let (best, samples) = measure_with(&make, &mavlink, chunk);
        print_row("mavlink RAW_IMU", chunk, mavlink.len(), best, samples);
        if samples != mavlink_frames {
            eprintln!("mavlink: decoded {samples} samples, input holds {mavlink_frames}");
            complete = false;
        }
    }
    for (label, format, input) in &cases {
        // Every case ends on a complete sample, so each line or pair must come out.
        let expected = expected_samples(format, input);
        for chunk in CHUNKS {
            let (best, samples) = measure(format, input, chunk);
            print_row(label, chunk, input.len(), best, samples);
            if samples != expected {
                eprintln!("{label}: decoded {samples} samples, input holds {expected}");
                complete = false;
            }
        }
    }
    Ok(complete)
}

/// RAW_IMU v2 frames (IMU 0) with noisy counts, an ATTITUDE frame after every tenth; and the
/// number of RAW_IMU frames.
fn mavlink_raw_imu(rng: &mut XorShift) -> (Vec<u8>, u64) {
    use mavlink::dialects::common::{MavMessage, ATTITUDE_DATA, RAW_IMU_DATA};
    let mut out = Vec::with_capacity(TARGET_BYTES + 64);
    let mut k: u64 = 0;
    while out.len() < TARGET_BYTES {
        let m = MavMessage::RAW_IMU(RAW_IMU_DATA {
            time_usec: 1000 * k,
            xacc: rng.around(0, 40),
            yacc: rng.around(0, 40),
            zacc: rng.around(1000, 40),
            xgyro: rng.around(0, 20),
            ygyro: rng.around(0, 20),
            zgyro: rng.around(0, 20),
            temperature: 2500,
            ..RAW_IMU_DATA::default()
        });
        out.extend(encode_v2(&m, k as u8));
        if k % 10 == 9 {
            let a = MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: k as u32,
                roll: 0.1,
                ..ATTITUDE_DATA::default()
            });
            out.extend(encode_v2(&a, k as u8));
        }
        k += 1;
    }
    (out, k)
}

/// One row of the table: `bytes` decoded in `best` in chunks of `chunk`, giving `samples`.
fn print_row(label: &str, chunk: usize, bytes: usize, best: Duration, samples: u64) {
    let secs = best.as_secs_f64().max(1e-9);
    let bytes_per_s = bytes as f64 / secs;
    println!(
        "{:<16} {:>7} {:>9.1} {:>10.0} {:>14.0} {:>11.0}",
        label,
        chunk,
        bytes as f64 / 1e6,
        bytes_per_s / 1e6,
        samples as f64 / secs,
        bytes_per_s / LINE_RATE_BYTES_PER_S,
    );
}

/// Samples the generated input holds: one per line, or one per 0x52 frame.
fn expected_samples(format: &WireFormat, input: &[u8]) -> u64 {
    let lines = || input.iter().filter(|&&b| b == b'\n').count() as u64;
    let pairs = || {
        input
            .chunks_exact(11)
            .filter(|f| f.get(1) == Some(&0x52))
            .count() as u64
    };
    match format {
        WireFormat::Text(_) => lines(),
        WireFormat::Witmotion(_) => pairs(),
        // The generated inputs start on a whole line or frame.
        WireFormat::Auto(_) if input.first() == Some(&0x55) => pairs(),
        WireFormat::Auto(_) => lines(),
        // Not a case of this table: the MAVLink case counts its messages as it writes them.
        WireFormat::Mavlink(c) => {
            let mut out = Vec::new();
            MavlinkDecoder::new(*c).feed(input, &mut out);
            out.len() as u64
        }
    }
}
