//! Reading MCAP recordings: ROS 2 bags (`ros2 bag record -s mcap`), the node's own
//! (`gazestab ros2 --record`), `gazestab run --mcap`'s, or any writer's with `ros2msg`
//! schemas and `cdr` messages. Topics whose type the node does not know are skipped and
//! listed ([`Messages::skipped`]).

use super::cdr::MESSAGE_ENCODING;
use super::schemas::{parse_schema_name, SCHEMA_ENCODING};
use super::{AnyMessage, RecordError, MESSAGE_TYPES};
use mcap::read::Options;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// Its topic.
    pub topic: String,
    /// When it was received or published (ns since the epoch, or since a simulated clock's
    /// start).
    pub log_time_ns: u64,
    /// Its publish time (the recorder's: the header stamp where there is one).
    pub publish_time_ns: u64,
    /// The message, or why it could not be decoded.
    pub message: Result<AnyMessage, String>,
}

/// A topic skipped for its schema or encoding.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct SkippedTopic {
    /// The topic.
    pub topic: String,
    /// Its schema name (empty if it has none).
    pub schema: String,
    /// Why it was skipped.
    pub reason: String,
    /// Messages on it.
    pub messages: u64,
}

/// An MCAP file read into memory.
#[derive(Debug)]
pub struct Recording {
    path: PathBuf,
    data: Vec<u8>,
}

impl Recording {
    /// Reads `path`; an error if it cannot be read or does not start with the MCAP magic.
    pub fn open(path: &Path) -> Result<Recording, RecordError> {
        let data = std::fs::read(path).map_err(|error| RecordError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Recording::from_bytes(path, data)
    }

    /// A recording from the bytes of a file (`path` names it in errors).
    pub fn from_bytes(path: &Path, data: Vec<u8>) -> Result<Recording, RecordError> {
        if !data.starts_with(mcap::MAGIC) {
            let head: Vec<String> = data.iter().take(8).map(|b| format!("{b:02x}")).collect();
            return Err(RecordError::NotMcap {
                path: path.to_path_buf(),
                found: if head.is_empty() {
                    "nothing (the file is empty)".into()
                } else {
                    head.join(" ")
                },
            });
        }
        Ok(Recording {
            path: path.to_path_buf(),
            data,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its size (bytes).
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True for an empty file (never: [`Recording::open`] needs the magic).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Its metadata records (name, key–values), in file order; reading stops at damage.
    pub fn metadata(&self) -> Vec<(String, BTreeMap<String, String>)> {
        let mut out = Vec::new();
        let Ok(reader) =
            mcap::read::LinearReader::new_with_options(&self.data, Options::IgnoreEndMagic.into())
        else {
            return out;
        };
        for record in reader {
            match record {
                Ok(mcap::records::Record::Metadata(m)) => out.push((m.name, m.metadata)),
                Ok(_) => {}
                Err(_) => break,
            }
        }
        out
    }

    /// The metadata record `name`, if any (the last of that name).
    pub fn metadata_named(&self, name: &str) -> Option<BTreeMap<String, String>> {
        self.metadata()
            .into_iter()
            .filter(|(n, _)| n == name)
            .map(|(_, m)| m)
            .next_back()
    }

    /// Messages per topic from the file's summary (statistics and channels), if it has one
    /// (a truncated file has none).
    pub fn message_counts(&self) -> Option<BTreeMap<String, u64>> {
        let summary = mcap::Summary::read(&self.data).ok()??;
        let stats = summary.stats.as_ref()?;
        let mut out = BTreeMap::new();
        for (id, n) in &stats.channel_message_counts {
            if let Some(ch) = summary.channels.get(id) {
                *out.entry(ch.topic.clone()).or_insert(0) += n;
            }
        }
        Some(out)
    }

    /// The messages in file order. With `allow_truncated` the stream ends quietly at damage
    /// (see [`Messages::damage`]); without, the damage is the last item, an error.
    pub fn messages(&self, allow_truncated: bool) -> Result<Messages<'_>, RecordError> {
        let options = if allow_truncated {
            Options::IgnoreEndMagic.into()
        } else {
            Default::default()
        };
        let stream = mcap::MessageStream::new_with_options(&self.data, options).map_err(|e| {
            RecordError::Damaged {
                path: self.path.clone(),
                messages: 0,
                error: e.to_string(),
            }
        })?;
        Ok(Messages {
            path: &self.path,
            stream,
            read: 0,
            skipped: BTreeMap::new(),
            allow_truncated,
            damage: None,
            done: false,
            complete: self.data.len() > 2 * mcap::MAGIC.len() && self.data.ends_with(mcap::MAGIC),
        })
    }

    /// Every message at once (for tests and small files); errors as [`Recording::messages`]
    /// without `allow_truncated`. Also returns the skipped topics.
    pub fn read_all(&self) -> Result<(Vec<Recorded>, Vec<SkippedTopic>), RecordError> {
        let mut it = self.messages(false)?;
        let mut out = Vec::new();
        for m in it.by_ref() {
            out.push(m?);
        }
        Ok((out, it.skipped()))
    }
}

/// The messages of a [`Recording`], decoded, in file order.
pub struct Messages<'a> {
    path: &'a Path,
    stream: mcap::MessageStream<'a>,
    read: u64,
    skipped: BTreeMap<String, SkippedTopic>,
    allow_truncated: bool,
    damage: Option<String>,
    done: bool,
    /// The file ends with the MCAP magic.
    complete: bool,
}

impl Messages<'_> {
    /// The topics skipped so far (unknown schema or encoding), by topic.
    pub fn skipped(&self) -> Vec<SkippedTopic> {
        self.skipped.values().cloned().collect()
    }

    /// With `allow_truncated`: the damage the stream ended at, if it did.
    pub fn damage(&self) -> Option<&str> {
        self.damage.as_deref()
    }

    /// Messages read so far (skipped ones included).
    pub fn read(&self) -> u64 {
        self.read
    }

    fn skip(&mut self, topic: &str, schema: &str, reason: String) {
        self.skipped
            .entry(topic.to_string())
            .or_insert_with(|| SkippedTopic {
                topic: topic.to_string(),
                schema: schema.to_string(),
                reason,
                messages: 0,
            })
            .messages += 1;
    }
}

impl Iterator for Messages<'_> {
    type Item = Result<Recorded, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let m = match self.stream.next() {
                None => {
                    self.done = true;
                    if !self.complete {
                        self.damage = Some(format!(
                            "no MCAP end magic: the file ends after {} messages",
                            self.read
                        ));
                    }
                    return None;
                }
                Some(Err(e)) => {
                    self.done = true;
                    if self.allow_truncated {
                        self.damage = Some(e.to_string());
                        return None;
                    }
                    return Some(Err(RecordError::Damaged {
                        path: self.path.to_path_buf(),
                        messages: self.read,
                        error: e.to_string(),
                    }));
                }
                Some(Ok(m)) => m,
            };
            self.read += 1;
            let ch = &m.channel;
            let (schema_name, schema_encoding) = ch
                .schema
                .as_ref()
                .map_or((String::new(), String::new()), |s| {
                    (s.name.clone(), s.encoding.clone())
                });
            if ch.message_encoding != MESSAGE_ENCODING {
                let reason = format!("message encoding '{}', not cdr", ch.message_encoding);
                self.skip(&ch.topic, &schema_name, reason);
                continue;
            }
            if schema_encoding != SCHEMA_ENCODING {
                let reason = if schema_name.is_empty() {
                    "no schema".to_string()
                } else {
                    format!("schema encoding '{schema_encoding}', not ros2msg")
                };
                self.skip(&ch.topic, &schema_name, reason);
                continue;
            }
            let known = parse_schema_name(&schema_name).filter(|t| MESSAGE_TYPES.contains(t));
            let Some(t) = known else {
                let reason = "a type the node does not read".to_string();
                self.skip(&ch.topic, &schema_name, reason);
                continue;
            };
            return Some(Ok(Recorded {
                topic: ch.topic.clone(),
                log_time_ns: m.log_time,
                publish_time_ns: m.publish_time,
                message: AnyMessage::decode(t, &m.data),
            }));
        }
        None
    }
}
