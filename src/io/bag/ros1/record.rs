//! The records of a ROS 1 bag (format 2.0): a header of `name=value` fields, each prefixed with
//! its u32 length, then a u32-length data part. The header's `op` field says what it is.
//!
//! Invariant: every length is checked against what is left of the header before it is used;
//! nothing here allocates by a length the file states.

/// Record kinds (the `op` header field).
pub mod op {
    pub const MSG_DATA: u8 = 0x02;
    pub const BAG_HEADER: u8 = 0x03;
    pub const INDEX_DATA: u8 = 0x04;
    pub const CHUNK: u8 = 0x05;
    pub const CHUNK_INFO: u8 = 0x06;
    pub const CONNECTION: u8 = 0x07;
}

/// The fields of a record header (or of a connection record's data, which has the same form).
#[derive(Debug)]
pub struct Fields<'a> {
    fields: Vec<(&'a [u8], &'a [u8])>,
}

impl<'a> Fields<'a> {
    /// Split `bytes` into fields; the error says what is wrong.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, String> {
        let mut fields = Vec::new();
        let mut rest = bytes;
        while !rest.is_empty() {
            let Some((len, tail)) = rest.split_first_chunk::<4>() else {
                return Err(format!(
                    "a header field length (4 bytes), found {} bytes",
                    rest.len()
                ));
            };
            let len = u32::from_le_bytes(*len) as usize;
            let Some(field) = tail.get(..len) else {
                return Err(format!(
                    "a header field of {len} bytes, found {} bytes",
                    tail.len()
                ));
            };
            let Some(eq) = field.iter().position(|&b| b == b'=') else {
                return Err(format!(
                    "a `name=value` header field, found `{}`",
                    String::from_utf8_lossy(field.get(..field.len().min(40)).unwrap_or(&[]))
                ));
            };
            let (name, value) = field.split_at(eq);
            fields.push((name, value.get(1..).unwrap_or(&[])));
            rest = tail.get(len..).unwrap_or(&[]);
        }
        Ok(Self { fields })
    }

    pub fn get(&self, name: &str) -> Option<&'a [u8]> {
        self.fields
            .iter()
            .find(|(n, _)| *n == name.as_bytes())
            .map(|(_, v)| *v)
    }

    pub fn need(&self, name: &str) -> Result<&'a [u8], String> {
        self.get(name)
            .ok_or_else(|| format!("a `{name}` header field, found none"))
    }

    pub fn op(&self) -> Result<u8, String> {
        match self.need("op")? {
            [b] => Ok(*b),
            v => Err(format!("a 1-byte `op` field, found {} bytes", v.len())),
        }
    }

    pub fn u32(&self, name: &str) -> Result<u32, String> {
        let v = self.need(name)?;
        <[u8; 4]>::try_from(v)
            .map(u32::from_le_bytes)
            .map_err(|_| format!("a 4-byte `{name}` field, found {} bytes", v.len()))
    }

    /// A ROS time (u32 seconds, u32 nanoseconds) as nanoseconds.
    pub fn time_ns(&self, name: &str) -> Result<i64, String> {
        let v = self.need(name)?;
        let (Some(s), Some(n)) = (v.get(..4), v.get(4..8)) else {
            return Err(format!("an 8-byte `{name}` field, found {} bytes", v.len()));
        };
        let s = u32::from_le_bytes([s[0], s[1], s[2], s[3]]);
        let n = u32::from_le_bytes([n[0], n[1], n[2], n[3]]);
        Ok(i64::from(s) * 1_000_000_000 + i64::from(n))
    }

    pub fn text(&self, name: &str) -> Result<String, String> {
        String::from_utf8(self.need(name)?.to_vec()).map_err(|_| format!("a UTF-8 `{name}` field"))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    pub(crate) fn field(name: &str, value: &[u8]) -> Vec<u8> {
        let mut v = ((name.len() + 1 + value.len()) as u32)
            .to_le_bytes()
            .to_vec();
        v.extend(name.as_bytes());
        v.push(b'=');
        v.extend(value);
        v
    }

    #[test]
    fn fields_are_split_and_typed() {
        let mut h = field("op", &[op::MSG_DATA]);
        h.extend(field("conn", &3u32.to_le_bytes()));
        let mut t = 10u32.to_le_bytes().to_vec();
        t.extend(5u32.to_le_bytes());
        h.extend(field("time", &t));
        h.extend(field("topic", b"/imu=x"));
        let f = Fields::parse(&h).unwrap();
        assert_eq!(f.op().unwrap(), op::MSG_DATA);
        assert_eq!(f.u32("conn").unwrap(), 3);
        assert_eq!(f.time_ns("time").unwrap(), 10_000_000_005);
        assert_eq!(
            f.text("topic").unwrap(),
            "/imu=x",
            "only the first = splits"
        );
        assert!(f.u32("missing").unwrap_err().contains("`missing`"));
        assert!(f.time_ns("conn").unwrap_err().contains("8-byte"));
    }

    #[test]
    fn a_field_longer_than_the_header_is_refused() {
        let mut h = field("op", &[2]);
        h.extend(1000u32.to_le_bytes());
        h.extend(b"conn=");
        assert!(Fields::parse(&h).unwrap_err().contains("1000 bytes"));
        assert!(Fields::parse(&[1, 0]).unwrap_err().contains("4 bytes"));
        let mut bad = 3u32.to_le_bytes().to_vec();
        bad.extend(b"abc");
        assert!(Fields::parse(&bad).unwrap_err().contains("name=value"));
    }

    proptest! {
        #[test]
        fn arbitrary_headers_never_panic(data in proptest::collection::vec(any::<u8>(), 0..200)) {
            if let Ok(f) = Fields::parse(&data) {
                let _ = (f.op(), f.u32("conn"), f.time_ns("time"), f.text("topic"));
            }
        }
    }
}
