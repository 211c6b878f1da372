//! Value parsers shared by the options.

/// Parse imu_tk2-style booleans.
pub fn parse_bool(s: &str) -> Result<bool, String> {
    match s.to_ascii_lowercase().as_str() {
        "true" | "1" | "yes" | "on" => Ok(true),
        "false" | "0" | "no" | "off" => Ok(false),
        _ => Err(format!("expected true, false, 1 or 0, found `{s}`")),
    }
}
