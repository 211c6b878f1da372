//! rosbag2's `metadata.yaml`: which files make up the bag (in order), their storage, and how
//! they are compressed.
//!
//! Only what reading needs is taken; unknown keys (newer versions add some) are ignored. The
//! topic list and counts it holds are not trusted for the messages that list topics: those are
//! counted while reading, so a bag whose metadata is stale still reads right.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::BagError;

#[derive(Deserialize)]
struct Doc {
    rosbag2_bagfile_information: Info,
}

#[derive(Deserialize)]
struct Info {
    #[serde(default)]
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: String,
    #[serde(default)]
    compression_mode: String,
}

/// How rosbag2 compressed a bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    None,
    /// Each file compressed whole (`x.db3.zstd`, `x.mcap.zstd`).
    File,
    /// Each message's payload a zstd frame.
    Message,
}

/// What a bag folder's metadata.yaml says.
#[derive(Debug, Clone, PartialEq)]
pub struct Metadata {
    /// `sqlite3` or `mcap` (as written; the files' magic bytes decide how they are read).
    pub storage: String,
    /// The files, in recording order, as paths beside metadata.yaml.
    pub files: Vec<PathBuf>,
    pub compression: Compression,
}

/// Read `dir/metadata.yaml`.
pub fn read(dir: &Path) -> Result<Metadata, BagError> {
    let path = dir.join("metadata.yaml");
    let text = std::fs::read_to_string(&path).map_err(|source| BagError::Io {
        path: path.clone(),
        source,
    })?;
    parse(&text, dir).map_err(|what| BagError::Metadata { path, what })
}

/// Parse the text of a metadata.yaml whose files are relative to `dir`.
pub fn parse(text: &str, dir: &Path) -> Result<Metadata, String> {
    let doc: Doc = serde_saphyr::from_str(text)
        .map_err(|e| format!("not rosbag2 metadata (rosbag2_bagfile_information): {e}"))?;
    let info = doc.rosbag2_bagfile_information;
    let compression = match (
        info.compression_format.as_str(),
        info.compression_mode.as_str(),
    ) {
        ("", _) | (_, "") | (_, "NONE") | (_, "none") => Compression::None,
        ("zstd", m) if m.eq_ignore_ascii_case("file") => Compression::File,
        ("zstd", m) if m.eq_ignore_ascii_case("message") => Compression::Message,
        (f, m) => {
            return Err(format!(
                "compression `{f}` in mode `{m}`: expected zstd in FILE or MESSAGE mode"
            ))
        }
    };
    if info.relative_file_paths.is_empty() {
        return Err("relative_file_paths: expected the bag's files, found none".into());
    }
    let files = info
        .relative_file_paths
        .iter()
        .map(|f| {
            // Older rosbag2 wrote the paths with the bag folder's name in front.
            let p = Path::new(f);
            match (p.components().count() > 1, p.file_name()) {
                (true, Some(name)) if !dir.join(p).exists() => dir.join(name),
                _ => dir.join(p),
            }
        })
        .collect();
    Ok(Metadata {
        storage: info.storage_identifier,
        files,
        compression,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPLIT: &str = r#"
rosbag2_bagfile_information:
  version: 9
  storage_identifier: sqlite3
  duration:
    nanoseconds: 2000000000
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  message_count: 400
  topics_with_message_count:
    - topic_metadata:
        name: /imu/data_raw
        type: sensor_msgs/msg/Imu
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 400
  compression_format: zstd
  compression_mode: MESSAGE
  relative_file_paths:
    - rec_0.db3
    - rec_1.db3
  files:
    - path: rec_0.db3
      message_count: 200
"#;

    #[test]
    fn a_split_message_compressed_bag() {
        let m = parse(SPLIT, Path::new("/bags/rec")).unwrap();
        assert_eq!(m.storage, "sqlite3");
        assert_eq!(
            m.files,
            vec![
                PathBuf::from("/bags/rec/rec_0.db3"),
                PathBuf::from("/bags/rec/rec_1.db3")
            ]
        );
        assert_eq!(m.compression, Compression::Message);
    }

    #[test]
    fn file_mode_and_no_compression() {
        let file = SPLIT.replace("MESSAGE", "FILE");
        assert_eq!(
            parse(&file, Path::new(".")).unwrap().compression,
            Compression::File
        );
        let none = SPLIT.replace("compression_format: zstd", "compression_format: \"\"");
        assert_eq!(
            parse(&none, Path::new(".")).unwrap().compression,
            Compression::None
        );
    }

    #[test]
    fn what_cannot_be_read_is_named() {
        let lz = SPLIT.replace("compression_format: zstd", "compression_format: lz4");
        assert!(parse(&lz, Path::new("."))
            .unwrap_err()
            .contains("compression `lz4`"));
        assert!(parse("a: 1", Path::new("."))
            .unwrap_err()
            .contains("rosbag2_bagfile_information"));
        let empty = SPLIT.replace("    - rec_0.db3\n    - rec_1.db3\n", "    []\n");
        let e = parse(
            &empty.replace("relative_file_paths:\n    []", "relative_file_paths: []"),
            Path::new("."),
        );
        assert!(e.unwrap_err().contains("relative_file_paths"));
    }
}
