//! rosbag2's SQLite storage (`.db3`): the `topics` table declares the topics, `messages` holds
//! one row per message (`topic_id`, `timestamp` = receive time in ns, `data` = the CDR
//! payload).
//!
//! Rows are read in `id` order, the order they were recorded in, which SQLite walks without a
//! sort (`id` is the rowid): one row at a time through SQLite's page cache, so memory does not
//! grow with the bag. The payloads of topics not read are not fetched. The file is opened
//! read-only; SQLite needs a real file, so a file-mode compressed `.db3.zstd` is first
//! decompressed to a temporary file ([`super::super::open`]).

use std::path::Path;

use rusqlite::{Connection as Db, OpenFlags};

use super::super::error::BagError;
use super::super::select::{Connection, Encoding, Visit};

pub fn read(path: &Path, shown: &Path, v: &mut dyn Visit) -> Result<(), BagError> {
    let err = |what| {
        move |source| BagError::Sqlite {
            path: shown.to_path_buf(),
            what,
            source,
        }
    };
    let db = Db::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(err("opening it"))?;
    {
        let mut q = db
            .prepare("SELECT id, name, type, serialization_format FROM topics")
            .map_err(err("its topics table"))?;
        let mut rows = q.query([]).map_err(err("its topics table"))?;
        while let Some(r) = rows.next().map_err(err("its topics table"))? {
            let id: i64 = r.get(0).map_err(err("topics.id"))?;
            let name: String = r.get(1).map_err(err("topics.name"))?;
            let type_name: String = r.get(2).map_err(err("topics.type"))?;
            let format: String = r.get(3).map_err(err("topics.serialization_format"))?;
            v.connection(&Connection {
                id: u32::try_from(id).unwrap_or(u32::MAX),
                topic: &name,
                type_name: &type_name,
                encoding: if format == "cdr" {
                    Encoding::Cdr
                } else {
                    Encoding::Other
                },
                encoding_name: &format,
                md5: None,
            })?;
        }
    }
    let mut q = db
        .prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY id")
        .map_err(err("its messages table"))?;
    let mut rows = q.query([]).map_err(err("its messages table"))?;
    while let Some(r) = rows.next().map_err(err("its messages table"))? {
        let id: i64 = r.get(0).map_err(err("messages.topic_id"))?;
        let t: i64 = r.get(1).map_err(err("messages.timestamp"))?;
        let id = u32::try_from(id).unwrap_or(u32::MAX);
        if v.wants(id) {
            let data = r
                .get_ref(2)
                .map_err(err("messages.data"))?
                .as_blob()
                .map_err(|e| err("messages.data")(e.into()))?;
            v.message(id, t, data)?;
        } else {
            v.message(id, t, &[])?;
        }
    }
    Ok(())
}
