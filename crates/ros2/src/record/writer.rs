//! Writing MCAP: [`McapFile`] (one thread, synchronous) and [`Recorder`] (a writer thread
//! behind a bounded queue, for the node).

use super::cdr::{self, MESSAGE_ENCODING};
use super::schemas::{self, SCHEMA_ENCODING};
use super::{time_ns, RecordError, Recordable};
use crate::msg::TypeName;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The MCAP profile of ROS 2 bags.
pub const PROFILE: &str = "ros2";

/// An MCAP file being written: a channel per topic, a schema per type (both added on first
/// use), zstd-compressed chunks, and the summary with its indexes at [`McapFile::finish`].
pub struct McapFile {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    schemas: HashMap<TypeName, u16>,
    channels: HashMap<String, (u16, TypeName)>,
    sequence: u32,
    written: u64,
}

impl std::fmt::Debug for McapFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapFile")
            .field("path", &self.path)
            .field("written", &self.written)
            .finish()
    }
}

impl McapFile {
    /// Creates (or truncates) `path`.
    pub fn create(path: &Path) -> Result<McapFile, RecordError> {
        let file = File::create(path).map_err(|error| RecordError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        let writer = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("gazestab ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| write_error(path, e))?;
        Ok(McapFile {
            path: path.to_path_buf(),
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: 0,
            written: 0,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Writes `m` on `topic` at `log_time_ns`; its publish time is its header stamp where it
    /// has one, else the log time.
    pub fn write<M: Recordable>(
        &mut self,
        topic: &str,
        m: &M,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let data = cdr::encode(m).map_err(|error| RecordError::Write {
            path: self.path.clone(),
            error: format!("{topic}: {error}"),
        })?;
        let publish = m.stamp().map_or(log_time_ns, time_ns);
        self.write_cdr(topic, M::TYPE, &data, log_time_ns, publish)
    }

    /// Writes an already encoded message (CDR with its encapsulation header) of type `t`.
    /// A topic keeps the type of its first message; another type on it is an error.
    pub fn write_cdr(
        &mut self,
        topic: &str,
        t: TypeName,
        data: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), RecordError> {
        let channel = match self.channels.get(topic) {
            Some(&(id, ty)) if ty == t => id,
            Some(&(_, ty)) => {
                return Err(RecordError::Write {
                    path: self.path.clone(),
                    error: format!(
                        "{topic}: a {}/{} message on a topic of {}/{}",
                        t.0, t.1, ty.0, ty.1
                    ),
                })
            }
            None => {
                let schema = self.schema(t)?;
                let id = self
                    .writer
                    .add_channel(schema, topic, MESSAGE_ENCODING, &BTreeMap::new())
                    .map_err(|e| write_error(&self.path, e))?;
                self.channels.insert(topic.to_string(), (id, t));
                id
            }
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| write_error(&self.path, e))?;
        self.written += 1;
        Ok(())
    }

    fn schema(&mut self, t: TypeName) -> Result<u16, RecordError> {
        if let Some(&id) = self.schemas.get(&t) {
            return Ok(id);
        }
        let text = schemas::definition(t).ok_or_else(|| RecordError::Write {
            path: self.path.clone(),
            error: format!("no message definition for {}/msg/{}", t.0, t.1),
        })?;
        let id = self
            .writer
            .add_schema(&schemas::schema_name(t), SCHEMA_ENCODING, text.as_bytes())
            .map_err(|e| write_error(&self.path, e))?;
        self.schemas.insert(t, id);
        Ok(id)
    }

    /// Writes a metadata record (`name`, key–value pairs).
    pub fn metadata(
        &mut self,
        name: &str,
        values: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata: values,
            })
            .map_err(|e| write_error(&self.path, e))
    }

    /// Writes the summary and footer and closes the file; returns the messages written.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.writer
            .finish()
            .map_err(|e| write_error(&self.path, e))?;
        let mut inner = self.writer.into_inner();
        std::io::Write::flush(&mut inner).map_err(|error| RecordError::Io {
            path: self.path.clone(),
            error,
        })?;
        Ok(self.written)
    }
}

fn write_error(path: &Path, e: mcap::McapError) -> RecordError {
    RecordError::Write {
        path: path.to_path_buf(),
        error: e.to_string(),
    }
}

/// The metadata record name of the recorder's own counts, written at the end.
pub const RECORD_METADATA: &str = "gazestab.record";

/// The most messages the recorder's queue holds.
pub const QUEUE_MESSAGES: usize = 4096;

/// The most bytes of encoded messages the recorder's queue holds (about 0.5 s of 640×480
/// rgb8 images at 30 Hz beside everything else would be 14 MB: this leaves room for a slow
/// disk's pauses without letting the queue eat the robot computer's memory).
pub const QUEUE_BYTES: usize = 256 << 20;

enum Item {
    Message {
        topic: String,
        ty: TypeName,
        data: Vec<u8>,
        log_time_ns: u64,
        publish_time_ns: u64,
    },
    /// A message encoded by the writer thread; `bytes` counted in the queue meanwhile.
    Owned {
        topic: String,
        ty: TypeName,
        encode: Box<dyn FnOnce() -> Result<Vec<u8>, String> + Send>,
        bytes: usize,
        log_time_ns: u64,
        publish_time_ns: u64,
    },
    Stop,
}

/// What a [`Recorder`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecordSummary {
    /// Messages written.
    pub written: u64,
    /// Messages dropped because the writer fell behind (queue full) or could not encode them.
    pub dropped: u64,
}

#[derive(Debug, Default)]
struct Counts {
    limit: usize,
    queued_bytes: AtomicUsize,
    dropped: AtomicU64,
}

/// A handle the node's threads give messages to ([`RecordHandle::record`]): it encodes the
/// message and queues it without ever waiting; a full queue drops it and counts it.
#[derive(Debug, Clone)]
pub struct RecordHandle {
    tx: SyncSender<Item>,
    counts: Arc<Counts>,
}

impl RecordHandle {
    /// Queues `m` on `topic` with log time `log_time_ns` (its publish time: the header stamp
    /// where there is one). Never blocks; returns false if the message was dropped.
    pub fn record<M: Recordable>(&self, topic: &str, m: &M, log_time_ns: u64) -> bool {
        let Ok(data) = cdr::encode(m) else {
            self.counts.dropped.fetch_add(1, Ordering::Relaxed);
            return false;
        };
        let publish_time_ns = m.stamp().map_or(log_time_ns, time_ns);
        self.enqueue(data.len(), || Item::Message {
            topic: topic.to_string(),
            ty: M::TYPE,
            data,
            log_time_ns,
            publish_time_ns,
        })
    }

    /// [`RecordHandle::record`] for a message the caller no longer needs: it is moved to the
    /// writer thread and encoded there (a 640×480 rgb8 image takes 1.4 ms to encode, which
    /// would otherwise delay the node's receive thread). Never blocks; false if dropped.
    pub fn record_owned<M: Recordable + Send + 'static>(
        &self,
        topic: &str,
        m: M,
        log_time_ns: u64,
    ) -> bool {
        let publish_time_ns = m.stamp().map_or(log_time_ns, time_ns);
        let n = m.approx_len();
        self.enqueue(n, || Item::Owned {
            topic: topic.to_string(),
            ty: M::TYPE,
            encode: Box::new(move || cdr::encode(&m)),
            bytes: n,
            log_time_ns,
            publish_time_ns,
        })
    }

    /// Reserves `n` bytes of the queue's budget and sends the item `make` builds; a message
    /// over the budget or a full (or closed) queue is dropped, counted and its bytes given
    /// back. Never blocks.
    fn enqueue(&self, n: usize, make: impl FnOnce() -> Item) -> bool {
        let drop_it = || {
            self.counts.queued_bytes.fetch_sub(n, Ordering::Relaxed);
            self.counts.dropped.fetch_add(1, Ordering::Relaxed);
            false
        };
        if self.counts.queued_bytes.fetch_add(n, Ordering::Relaxed) + n > self.counts.limit {
            return drop_it();
        }
        match self.tx.try_send(make()) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => drop_it(),
        }
    }

    /// Messages dropped so far.
    pub fn dropped(&self) -> u64 {
        self.counts.dropped.load(Ordering::Relaxed)
    }
}

/// Records to an MCAP file on its own thread. The threads that hand it messages hold
/// [`RecordHandle`]s; [`Recorder::finish`] writes what is queued, the counts
/// ([`RECORD_METADATA`]) and the summary, and closes the file.
pub struct Recorder {
    handle: RecordHandle,
    thread: Option<JoinHandle<Result<u64, RecordError>>>,
    path: PathBuf,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .finish()
    }
}

impl Recorder {
    /// Creates `path` and starts the writer thread; `metadata` records (name, key–values) are
    /// written first (the node's set-up: robot, method, clock origin, topics).
    pub fn start(
        path: &Path,
        metadata: Vec<(String, BTreeMap<String, String>)>,
    ) -> Result<Recorder, RecordError> {
        Recorder::with_queue(path, metadata, QUEUE_MESSAGES, QUEUE_BYTES)
    }

    /// [`Recorder::start`] with a queue of at most `messages` messages and `bytes` bytes
    /// (the node's: [`QUEUE_MESSAGES`], [`QUEUE_BYTES`]).
    pub fn with_queue(
        path: &Path,
        metadata: Vec<(String, BTreeMap<String, String>)>,
        messages: usize,
        bytes: usize,
    ) -> Result<Recorder, RecordError> {
        let mut file = McapFile::create(path)?;
        for (name, values) in metadata {
            file.metadata(&name, values)?;
        }
        let (tx, rx) = sync_channel(messages.max(1));
        let counts = Arc::new(Counts {
            limit: bytes,
            ..Counts::default()
        });
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn({
                let counts = counts.clone();
                move || write_loop(file, rx, counts)
            })
            .map_err(|error| RecordError::Io {
                path: path.to_path_buf(),
                error,
            })?;
        Ok(Recorder {
            handle: RecordHandle { tx, counts },
            thread: Some(thread),
            path: path.to_path_buf(),
        })
    }

    /// A handle for a thread that records.
    pub fn handle(&self) -> RecordHandle {
        self.handle.clone()
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes what is queued, the counts and the summary; closes the file. Messages handed
    /// in after this are dropped.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        let _ = self.handle.tx.send(Item::Stop);
        let written = match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r?,
            _ => {
                return Err(RecordError::Write {
                    path: self.path.clone(),
                    error: "the writer thread panicked".into(),
                })
            }
        };
        Ok(RecordSummary {
            written,
            dropped: self.handle.dropped(),
        })
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Some(t) = self.thread.take() {
            let _ = self.handle.tx.send(Item::Stop);
            let _ = t.join();
        }
    }
}

/// The writer thread: writes each queued message, says (at most once a second) when
/// messages were dropped, and at `Stop` writes the counts and closes the file.
fn write_loop(
    mut file: McapFile,
    rx: Receiver<Item>,
    counts: Arc<Counts>,
) -> Result<u64, RecordError> {
    let mut said_dropped = 0;
    let mut last_said = Instant::now();
    let mut failure: Option<RecordError> = None;
    loop {
        let item = match rx.recv_timeout(Duration::from_millis(500)) {
            Ok(item) => Some(item),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => Some(Item::Stop),
        };
        let dropped = counts.dropped.load(Ordering::Relaxed);
        if dropped > said_dropped && last_said.elapsed() >= Duration::from_secs(1) {
            eprintln!(
                "gazestab record: {} messages dropped so far (the writer of {} fell behind)",
                dropped,
                file.path().display()
            );
            said_dropped = dropped;
            last_said = Instant::now();
        }
        let (topic, ty, data, log_time_ns, publish_time_ns) = match item {
            None => continue,
            Some(Item::Stop) => break,
            Some(Item::Message {
                topic,
                ty,
                data,
                log_time_ns,
                publish_time_ns,
            }) => {
                counts.queued_bytes.fetch_sub(data.len(), Ordering::Relaxed);
                (topic, ty, data, log_time_ns, publish_time_ns)
            }
            Some(Item::Owned {
                topic,
                ty,
                encode,
                bytes,
                log_time_ns,
                publish_time_ns,
            }) => {
                counts.queued_bytes.fetch_sub(bytes, Ordering::Relaxed);
                match encode() {
                    Ok(data) => (topic, ty, data, log_time_ns, publish_time_ns),
                    Err(_) => {
                        counts.dropped.fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                }
            }
        };
        if failure.is_none() {
            if let Err(e) = file.write_cdr(&topic, ty, &data, log_time_ns, publish_time_ns) {
                eprintln!("gazestab record: {e}; recording stopped");
                failure = Some(e);
            }
        } else {
            counts.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
    if let Some(e) = failure {
        let _ = file.finish();
        return Err(e);
    }
    let mut values = BTreeMap::new();
    values.insert("written".to_string(), file.written().to_string());
    values.insert(
        "dropped".to_string(),
        counts.dropped.load(Ordering::Relaxed).to_string(),
    );
    file.metadata(RECORD_METADATA, values)?;
    file.finish()
}
