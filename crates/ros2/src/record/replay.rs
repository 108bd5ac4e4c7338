//! `gazestab replay`: the node's logic run offline over a recording.
//!
//! The recorded joint states, IMU samples, camera infos, images, methods and targets are fed
//! in log-time order (the order the node received them) to a [`NodeCore`]; each image also
//! goes through a [`SlipTracker`] (the OKR's slip, as the node's slip thread computes it) and
//! through eq. 9's Farnebäck flow of its centred window (the stabilization index of the
//! recorded images, as `gazestab run` measures it). The core ticks:
//!
//! * at the node's own tick times, when the recording is the node's (`gazestab ros2
//!   --record`: its metadata gives the clock origin, and each recorded
//!   `/gazestab/diagnostics` array starts with its tick's time), so that every replayed tick
//!   can be compared with the recorded one;
//!   likewise for a simulated run (`gazestab run --mcap`, its clock from 0);
//! * else at the control rate, from the first message's log time.
//!
//! Messages are read in file order and put in log-time order within a window of
//! [`REORDER_WINDOW_S`] (the node's writer thread receives messages from two threads, so the
//! file is in log-time order only up to a few milliseconds).
//!
//! Differences from the live node: the node computes the slip on its own thread and stores it
//! when the flow is done (some milliseconds after the image arrived); the replay stores it at
//! the image's log time. A live recording therefore replays to the same commands except for
//! the ticks around each image (see `docs/ros2.md`).

use super::reader::{Recording, SkippedTopic};
use super::writer::RECORD_METADATA;
use super::{AnyMessage, RecordError, SlipEvent, SLIP_TOPIC};
use crate::config::NodeConfig;
use crate::core::{NodeCore, NodeCounters, SlipTracker, DIAGNOSTICS_LAYOUT};
use crate::error::NodeError;
use crate::msg::{DiagnosticArray, JointState};
use gazestab_core::control::{FaultEvent, Faults, Method};
use gazestab_core::robot::Robot;
use gazestab_flow::{
    stabilization_index_of_window, Farneback, FlowField, GrayView, Region, SlipConfig,
};
use serde_json::{json, Value};
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::fmt::Write as _;

/// The metadata record name of the node's set-up, written first by `gazestab ros2 --record`.
pub const NODE_METADATA: &str = "gazestab.node";

/// The metadata record name of a simulated run's set-up (`gazestab run --mcap`).
pub const SIM_RUN_METADATA: &str = "gazestab.run";

/// How far (s of log time) the reader looks ahead to put the messages in log-time order.
pub const REORDER_WINDOW_S: f64 = 0.5;

/// Options of [`replay`].
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// The method; `None`: the recording's (the node's metadata and its method topic), or
    /// the node's default for another tool's recording. A given method ignores the recorded
    /// method changes.
    pub method: Option<Method>,
    /// The node configuration; `None`: the recording's (its metadata), else the default.
    pub config: Option<NodeConfig>,
    /// Replay a truncated file up to its damage instead of failing.
    pub allow_truncated: bool,
}

/// One replayed control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayTick {
    /// Node time (s since the clock origin).
    pub t: f64,
    /// The last accepted joint positions, model order (NaN before the first).
    pub q: Vec<f64>,
    /// The command the node would have given (rad/s), command order.
    pub command: Vec<f64>,
    /// The diagnostics array ([`DIAGNOSTICS_LAYOUT`]).
    pub diagnostics: Vec<f64>,
    /// Fault names, `|`-separated, or `none`.
    pub faults: String,
    /// The recorded command of the same tick, if the recording has it.
    pub recorded_command: Option<Vec<f64>>,
    /// The recorded diagnostics array of the same tick, if the recording has it.
    pub recorded_diagnostics: Option<Vec<f64>>,
}

/// Everything a replay produced.
#[derive(Debug, Clone)]
pub struct ReplayLog {
    /// The recording.
    pub source: String,
    /// The robot's name.
    pub robot: String,
    /// The method at the start.
    pub method: Method,
    /// Joint names, model order (the `q_` columns).
    pub joint_names: Vec<String>,
    /// The command array's joint names.
    pub command_names: Vec<String>,
    /// The node clock's origin (s since the epoch).
    pub origin_sec: i64,
    /// `recorded` (the node's tick times) or `uniform` (the control rate).
    pub tick_times: &'static str,
    /// Per tick.
    pub ticks: Vec<ReplayTick>,
    /// Eq. 9's φ_rmse per recorded frame pair, `(t, deg/s)`.
    pub frames: Vec<(f64, f64)>,
    /// Every `/diagnostics` array the node would have published.
    pub ros_diagnostics: Vec<DiagnosticArray>,
    /// The controller's pathway changes.
    pub fault_events: Vec<FaultEvent>,
    /// The handlers' counters.
    pub counters: NodeCounters,
    /// Messages per topic.
    pub topics: BTreeMap<String, u64>,
    /// Topics skipped for their type or encoding.
    pub skipped: Vec<SkippedTopic>,
    /// Topics of a known type that the node does not read (names unlike the configuration's).
    pub unused: Vec<String>,
    /// Messages of a known type that could not be decoded.
    pub undecodable: u64,
    /// The recorder's own counts (written, dropped), if the recording has them.
    pub recorder: BTreeMap<String, String>,
    /// With `allow_truncated`: where the file broke off.
    pub damage: Option<String>,
    /// Warnings (e.g. the recorded method name unknown).
    pub warnings: Vec<String>,
    /// True if the slips were stored at the node's recorded slip events ([`SLIP_TOPIC`]),
    /// false if at each image's arrival.
    pub slip_at_events: bool,
    /// Slip events whose frame was not in the recording (e.g. the image was dropped).
    pub slip_events_unmatched: u64,
    /// Slip events whose result (slip, none, flow failed) the replay did not reproduce.
    pub slip_results_differ: u64,
}

/// What the event queue holds, in log-time order.
enum Event {
    Message(String, Box<Result<AnyMessage, String>>),
    Tick(f64, Vec<f64>),
}

struct Queued {
    key: (u64, u8, u64),
    event: Event,
}

impl PartialEq for Queued {
    fn eq(&self, o: &Self) -> bool {
        self.key == o.key
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.key.cmp(&o.key)
    }
}

/// Eq. 9 on consecutive recorded frames: Farnebäck flow of the centred window at full
/// resolution, as the evaluation camera of `gazestab run` measures it.
struct Eq9 {
    flow: Farneback,
    field: FlowField,
    prev: Option<(f64, usize, usize, Vec<u8>)>,
}

impl Eq9 {
    fn new() -> Result<Eq9, NodeError> {
        let mut flow = Farneback::new(SlipConfig::default().params).map_err(NodeError::Slip)?;
        flow.set_max_threads(1);
        Ok(Eq9 {
            flow,
            field: FlowField::default(),
            prev: None,
        })
    }

    fn push(&mut self, t: f64, w: usize, h: usize, pixels: &[u8], fx: f64) -> Option<f64> {
        let phi = match &self.prev {
            Some((tp, pw, ph, p)) if (*pw, *ph) == (w, h) && t > *tp => {
                let a = GrayView::new(w, h, p).ok()?;
                let b = GrayView::new(w, h, pixels).ok()?;
                self.flow
                    .calc_window(a, b, &Region::central(w, h), &mut self.field)
                    .ok()
                    .and_then(|_| {
                        stabilization_index_of_window(&self.field, fx, 1.0 / (t - tp)).ok()
                    })
            }
            _ => None,
        };
        match &mut self.prev {
            Some(p) if p.3.len() == pixels.len() => {
                p.3.copy_from_slice(pixels);
                (p.0, p.1, p.2) = (t, w, h);
            }
            _ => self.prev = Some((t, w, h, pixels.to_vec())),
        }
        phi
    }
}

/// Replays `recording` on `robot`. Errors: a file that breaks off (unless
/// `allow_truncated`), a configuration or method the node would refuse.
pub fn replay(
    recording: &Recording,
    robot: &Robot,
    options: &ReplayOptions,
) -> Result<ReplayLog, String> {
    let path = recording.path().display().to_string();
    let node_meta = recording.metadata_named(NODE_METADATA);
    let mut warnings = Vec::new();
    let config = match (&options.config, &node_meta) {
        (Some(c), _) => c.clone(),
        (None, Some(m)) => match m.get("config_toml").filter(|t| !t.trim().is_empty()) {
            Some(text) => NodeConfig::parse(text)
                .map_err(|e| format!("{path}: the recorded node configuration: {e}"))?,
            None => NodeConfig::default(),
        },
        (None, None) => NodeConfig::default(),
    };
    let recorded_method = node_meta
        .as_ref()
        .or(recording.metadata_named(SIM_RUN_METADATA).as_ref())
        .and_then(|m| m.get("method"))
        .cloned();
    let recorded_method = recorded_method
        .as_ref()
        .and_then(|m| match m.parse::<Method>() {
            Ok(m) => Some(m),
            Err(e) => {
                warnings.push(format!("the recorded method '{m}': {e}"));
                None
            }
        });
    let method = options
        .method
        .or(recorded_method)
        .unwrap_or(Method::ReafferenceFull);
    // A simulated run (`gazestab run --mcap`) is on the simulated clock, from 0.
    let sim_run = recording.metadata_named(SIM_RUN_METADATA);
    let origin = node_meta
        .as_ref()
        .and_then(|m| m.get("origin_sec"))
        .and_then(|s| s.parse::<i64>().ok())
        .or(sim_run.as_ref().map(|_| 0));
    if let (Some(m), Some(r)) = (&node_meta, Some(&robot.name)) {
        if m.get("robot").is_some_and(|n| n != r) {
            warnings.push(format!(
                "recorded with robot '{}', replayed on '{r}'",
                m["robot"]
            ));
        }
    }
    let topics = config.topics.clone();
    // The node's own recording: tick at its recorded tick times.
    // (Unless its summary says it has no diagnostics arrays, e.g. all dropped: then uniform.)
    let has_ticks = recording
        .message_counts()
        .is_none_or(|c| c.get(&topics.diagnostics).is_some_and(|&n| n > 0));
    let recorded_ticks = origin.is_some() && has_ticks;
    let sim_time = node_meta
        .as_ref()
        .is_some_and(|m| m.get("use_sim_time").is_some_and(|v| v == "true"));
    // The node's slip events: store each slip when the node's slip thread did.
    let slip_events = recording.message_counts().map_or(node_meta.is_some(), |c| {
        c.get(SLIP_TOPIC).is_some_and(|&n| n > 0)
    });
    let mut frames: std::collections::VecDeque<crate::core::GrayFrame> = Default::default();
    let period_ns = (1e9 / config.control_rate_hz).round() as u64;
    let window_ns = (REORDER_WINDOW_S * 1e9) as u64;

    let mut tracker = SlipTracker::new(robot, config.slip.downscale).map_err(|e| e.to_string())?;
    let mut eq9 = Eq9::new().map_err(|e| e.to_string())?;
    let mut core: Option<NodeCore> = None;
    let mut origin_sec = origin.unwrap_or(0);
    let joint_names: Vec<String> = (0..robot.nq())
        .map(|i| robot.joint_name(i).to_string())
        .collect();
    let mut q = vec![f64::NAN; robot.nq()];
    let mut log = ReplayLog {
        source: path.clone(),
        robot: robot.name.clone(),
        method,
        joint_names: joint_names.clone(),
        command_names: Vec::new(),
        origin_sec,
        tick_times: if recorded_ticks {
            "recorded"
        } else {
            "uniform"
        },
        ticks: Vec::new(),
        frames: Vec::new(),
        ros_diagnostics: Vec::new(),
        fault_events: Vec::new(),
        counters: NodeCounters::default(),
        topics: BTreeMap::new(),
        skipped: Vec::new(),
        unused: Vec::new(),
        undecodable: 0,
        recorder: recording
            .metadata_named(RECORD_METADATA)
            .unwrap_or_default(),
        damage: None,
        warnings,
        slip_at_events: slip_events,
        slip_events_unmatched: 0,
        slip_results_differ: 0,
    };
    let mut recorded_commands: Vec<(u64, Vec<f64>)> = Vec::new();
    let mut tick_ns: Vec<u64> = Vec::new();
    let mut unused = std::collections::BTreeSet::new();
    let mut heap: BinaryHeap<Reverse<Queued>> = BinaryHeap::new();
    let mut seq = 0u64;
    let mut newest = 0u64;
    let mut next_tick: Option<u64> = None;
    let mut messages = recording
        .messages(options.allow_truncated)
        .map_err(|e| e.to_string())?;
    let mut input_done = false;
    loop {
        // Fill the queue until its oldest event is a window older than the newest read.
        while !input_done && heap.peek().is_none_or(|e| e.0.key.0 + window_ns > newest) {
            match messages.next() {
                None => input_done = true,
                Some(Err(e)) => return Err(e.to_string()),
                Some(Ok(m)) => {
                    *log.topics.entry(m.topic.clone()).or_insert(0) += 1;
                    newest = newest.max(m.log_time_ns);
                    seq += 1;
                    // The node's diagnostics mark its ticks.
                    if recorded_ticks && m.topic == topics.diagnostics {
                        if let Ok(AnyMessage::Float64MultiArray(a)) = &m.message {
                            if let Some(&t) = a.data.first().filter(|t| t.is_finite()) {
                                // On simulated time the ticks are not on the log times'
                                // (system) clock: the tick is placed at its publication.
                                let key = if sim_time {
                                    m.log_time_ns
                                } else {
                                    origin_ns(origin_sec, t)
                                };
                                heap.push(Reverse(Queued {
                                    key: (key, 1, seq),
                                    event: Event::Tick(t, a.data.clone()),
                                }));
                            }
                        }
                        continue;
                    }
                    heap.push(Reverse(Queued {
                        key: (m.log_time_ns, 0, seq),
                        event: Event::Message(m.topic, Box::new(m.message)),
                    }));
                }
            }
        }
        let Some(Reverse(item)) = heap.pop() else {
            break;
        };
        let key = item.key.0;
        if core.is_none() {
            if origin.is_none() {
                origin_sec = (key / 1_000_000_000) as i64;
                log.origin_sec = origin_sec;
            }
            let c = NodeCore::new(robot, method, &config, origin_sec).map_err(|e| e.to_string())?;
            log.command_names = c.command_joint_names();
            core = Some(c);
            next_tick = Some(key.div_ceil(period_ns) * period_ns);
        }
        let Some(c) = core.as_mut() else { break };
        // Uniform ticks up to this event.
        if !recorded_ticks {
            while let Some(nt) = next_tick.filter(|&nt| nt < key) {
                let t = (nt as i128 - origin_sec as i128 * 1_000_000_000) as f64 * 1e-9;
                tick(c, t, &q, None, &mut log);
                tick_ns.push(nt);
                next_tick = Some(nt + period_ns);
            }
        }
        match item.event {
            Event::Tick(t, recorded) => {
                tick(c, t, &q, Some(recorded), &mut log);
                tick_ns.push(key);
            }
            Event::Message(topic, m) => match *m {
                Err(_) => {
                    if is_input(&topics, &topic) {
                        c.on_undecodable();
                    }
                    log.undecodable += 1;
                }
                Ok(AnyMessage::JointState(js)) if topic == topics.joint_states => {
                    if c.on_joint_state(&js) {
                        copy_positions(&js, &joint_names, &mut q);
                    }
                }
                Ok(AnyMessage::Imu(imu)) if topic == topics.imu => {
                    c.on_imu(&imu);
                }
                Ok(AnyMessage::CameraInfo(ci)) if topic == topics.camera_info => {
                    let _ = c.on_camera_info(&ci);
                }
                Ok(AnyMessage::Image(img)) if topic == topics.image => {
                    if let Some(frame) = c.on_image(&img) {
                        let fx = frame.camera.map_or(
                            robot.intrinsics.fx * frame.width as f64
                                / robot.intrinsics.width as f64,
                            |k| k.fx,
                        );
                        if let Some(phi) =
                            eq9.push(frame.t, frame.width, frame.height, &frame.pixels, fx)
                        {
                            log.frames.push((frame.t, phi));
                        }
                        if slip_events {
                            frames.push_back(frame);
                            if frames.len() > 64 {
                                frames.pop_front();
                            }
                        } else {
                            let r = tracker.process(frame);
                            apply_slip(c, r);
                        }
                    }
                }
                Ok(AnyMessage::Float64MultiArray(a)) if topic == SLIP_TOPIC => {
                    let ev = SlipEvent::from_message(&a);
                    let at = ev.and_then(|e| frames.iter().position(|f| f.t == e.t_frame));
                    match (ev, at) {
                        (Some(e), Some(i)) => {
                            frames.drain(..i);
                            if let Some(f) = frames.pop_front() {
                                let r = tracker.process(f);
                                if SlipEvent::of(e.t_frame, &r).result != e.result {
                                    log.slip_results_differ += 1;
                                }
                                apply_slip(c, r);
                            }
                        }
                        _ => log.slip_events_unmatched += 1,
                    }
                }
                Ok(AnyMessage::String(s)) if topic == topics.method => {
                    if options.method.is_none() {
                        if let Err(e) = c.on_method(&s.data) {
                            log.warnings.push(format!("{topic}: {e}"));
                        }
                    }
                }
                Ok(AnyMessage::Point(p)) if topic == topics.target => {
                    c.on_target(&p);
                }
                Ok(AnyMessage::Float64MultiArray(a)) if topic == topics.command => {
                    recorded_commands.push((key, a.data));
                }
                Ok(AnyMessage::Float64MultiArray(_)) if topic == topics.diagnostics => {}
                Ok(AnyMessage::String(_)) if topic == topics.faults => {}
                Ok(AnyMessage::DiagnosticArray(_)) if topic == topics.ros_diagnostics => {}
                _ => {
                    unused.insert(topic);
                }
            },
        }
    }
    log.damage = messages.damage().map(str::to_string);
    log.skipped = messages.skipped();
    log.unused = unused.into_iter().collect();
    if let Some(c) = &core {
        log.counters = c.counters();
        log.fault_events = c.controller().fault_log().iter().copied().collect();
    }
    // Each recorded command belongs to the last tick at or before its log time.
    for (t, cmd) in recorded_commands {
        let i = tick_ns.partition_point(|&k| k <= t);
        if i > 0 && log.ticks[i - 1].recorded_command.is_none() {
            log.ticks[i - 1].recorded_command = Some(cmd);
        }
    }
    Ok(log)
}

/// Nanoseconds since the epoch of node time `t` (s since `origin_sec`).
fn origin_ns(origin_sec: i64, t: f64) -> u64 {
    let ns = origin_sec as i128 * 1_000_000_000 + (t * 1e9).round() as i128;
    ns.clamp(0, u64::MAX as i128) as u64
}

fn is_input(t: &crate::config::Topics, topic: &str) -> bool {
    [
        &t.joint_states,
        &t.imu,
        &t.image,
        &t.camera_info,
        &t.method,
        &t.target,
    ]
    .iter()
    .any(|n| n.as_str() == topic)
}

fn apply_slip(c: &mut NodeCore, r: Result<Option<gazestab_core::control::SlipSample>, String>) {
    match r {
        Ok(Some(s)) => c.push_slip(s),
        Ok(None) => {}
        Err(_) => c.on_flow_failed(),
    }
}

fn copy_positions(js: &JointState, names: &[String], q: &mut [f64]) {
    for (n, p) in js.name.iter().zip(&js.position) {
        if let Some(i) = names.iter().position(|x| x == n) {
            q[i] = *p;
        }
    }
}

fn tick(c: &mut NodeCore, t: f64, q: &[f64], recorded: Option<Vec<f64>>, log: &mut ReplayLog) {
    let out = c.tick(t);
    if let Some(a) = c.ros_diagnostics(t) {
        log.ros_diagnostics.push(a);
    }
    log.ticks.push(ReplayTick {
        t,
        q: q.to_vec(),
        command: out.command,
        diagnostics: out.diagnostics,
        faults: out.faults,
        recorded_command: None,
        recorded_diagnostics: recorded,
    });
}

/// How the replayed ticks compare with the recorded ones.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Comparison {
    /// Ticks with a recorded command.
    pub commands: usize,
    /// Largest |replayed − recorded| command entry (rad/s).
    pub max_command_diff: f64,
    /// Ticks with a recorded diagnostics array.
    pub diagnostics: usize,
    /// Largest |replayed − recorded| diagnostics entry (the values, not the fault bits).
    pub max_diagnostics_diff: f64,
    /// Entries finite on one side and not on the other, or arrays of other lengths.
    pub mismatched: usize,
    /// Ticks whose fault bits (the diagnostics' last two entries) differ.
    pub fault_bits_differ: usize,
}

/// Index of the first fault-bit entry of the diagnostics array.
const FAULT_BITS: usize = 16;

impl ReplayLog {
    /// The replayed commands and diagnostics against the recorded ones.
    pub fn comparison(&self) -> Comparison {
        let mut c = Comparison::default();
        let diff = |a: &[f64], b: &[f64], max: &mut f64, bad: &mut usize| {
            if a.len() != b.len() {
                *bad += 1;
                return;
            }
            for (x, y) in a.iter().zip(b) {
                if x.is_finite() && y.is_finite() {
                    *max = max.max((x - y).abs());
                } else if x.is_finite() != y.is_finite() {
                    *bad += 1;
                }
            }
        };
        for t in &self.ticks {
            if let Some(r) = &t.recorded_command {
                c.commands += 1;
                diff(&t.command, r, &mut c.max_command_diff, &mut c.mismatched);
            }
            if let Some(r) = &t.recorded_diagnostics {
                c.diagnostics += 1;
                // The values, then the fault bits (equal or not).
                let n = FAULT_BITS.min(r.len()).min(t.diagnostics.len());
                diff(
                    &t.diagnostics[..n],
                    &r[..n],
                    &mut c.max_diagnostics_diff,
                    &mut c.mismatched,
                );
                if t.diagnostics[n..] != r[n..] {
                    c.fault_bits_differ += 1;
                }
            }
        }
        c
    }

    /// Eq. 9's stabilization index of the recorded images (deg/s): the mean φ_rmse over
    /// their frame pairs; NaN without any.
    pub fn stabilization_index_deg_s(&self) -> f64 {
        if self.frames.is_empty() {
            return f64::NAN;
        }
        self.frames.iter().map(|f| f.1).sum::<f64>() / self.frames.len() as f64
    }

    /// The time series, as `gazestab run`'s `timeseries.csv` where its columns apply:
    /// `t_s`, `q_<joint>` (the last joint state, model order), `cmd_<joint>` (the command
    /// array's joints), the gyro and slip afference / reafference / exafference,
    /// `phi_rmse_deg_s` (eq. 9 of the latest recorded frame pair), `faults` (the controller's
    /// bits), `node_faults` (the node's bits).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t_s");
        for n in &self.joint_names {
            let _ = write!(s, ",q_{n}");
        }
        for n in &self.command_names {
            let _ = write!(s, ",cmd_{n}");
        }
        for name in &DIAGNOSTICS_LAYOUT[1..16] {
            let _ = write!(s, ",{name}");
        }
        s.push_str(",phi_rmse_deg_s,faults,node_faults\n");
        let mut f = 0;
        let mut phi: Option<f64> = None;
        for r in &self.ticks {
            while f < self.frames.len() && self.frames[f].0 <= r.t + 1e-9 {
                phi = Some(self.frames[f].1);
                f += 1;
            }
            let _ = write!(s, "{:.4}", r.t);
            for v in r.q.iter().chain(&r.command) {
                let _ = write!(s, ",{v:.7}");
            }
            for v in r.diagnostics.iter().skip(1).take(15) {
                let _ = write!(s, ",{v:.7}");
            }
            match phi {
                Some(p) => {
                    let _ = write!(s, ",{p:.5}");
                }
                None => s.push(','),
            }
            let bits = |i: usize| r.diagnostics.get(i).map_or(0, |&b| b as u32);
            let _ = writeln!(s, ",{},{}", bits(16), bits(17));
        }
        s
    }

    /// The `/gazestab/diagnostics` arrays the node would have published, one row per tick,
    /// columns [`DIAGNOSTICS_LAYOUT`], then `faults` (the names).
    pub fn diagnostics_csv(&self) -> String {
        let mut s = DIAGNOSTICS_LAYOUT.join(",");
        s.push_str(",faults\n");
        for r in &self.ticks {
            let row: Vec<String> = r.diagnostics.iter().map(|v| format!("{v}")).collect();
            let _ = writeln!(s, "{},{}", row.join(","), r.faults);
        }
        s
    }

    /// The `/diagnostics` arrays, one JSON object per line.
    pub fn ros_diagnostics_jsonl(&self) -> String {
        let mut s = String::new();
        for a in &self.ros_diagnostics {
            s.push_str(&serde_json::to_string(a).unwrap_or_default());
            s.push('\n');
        }
        s
    }

    /// The summary, as `gazestab run`'s `summary.json` where its keys apply, with the
    /// replay's own (the recording, what was read and skipped, the comparison with the
    /// recorded ticks).
    pub fn summary_json(&self) -> Value {
        let info = Faults::SATURATED.0 | Faults::POSITION_LIMITED.0;
        let fault_ticks = self
            .ticks
            .iter()
            .filter(|r| {
                r.diagnostics
                    .get(16)
                    .is_some_and(|&b| (b as u32) & !info != 0)
            })
            .count();
        let si = self.stabilization_index_deg_s();
        let c = self.comparison();
        let counters = self.counters;
        json!({
            "recording": self.source,
            "method": self.method.as_str(),
            "robot": self.robot,
            "stabilization_index_deg_s": if si.is_finite() { json!(si) } else { Value::Null },
            "frames": self.frames.len(),
            "fault_ticks": fault_ticks,
            "ticks": self.ticks.len(),
            "tick_times": self.tick_times,
            "origin_sec": self.origin_sec,
            "command_joints": self.command_names,
            "metric": "eq. 9 on Farnebäck flow (OpenCV-exact) of the recorded images' centred window",
            "counters": {
                "joint_states": counters.joint_states,
                "imu": counters.imu,
                "images": counters.images,
                "slips": counters.slips,
                "out_of_order": counters.out_of_order,
                "malformed": counters.malformed,
                "ticks": counters.ticks,
            },
            "topics": self.topics,
            "skipped_topics": self.skipped.iter().map(|s| json!({
                "topic": s.topic, "schema": s.schema, "reason": s.reason, "messages": s.messages,
            })).collect::<Vec<_>>(),
            "unused_topics": self.unused,
            "undecodable": self.undecodable,
            "recorder": self.recorder,
            "truncated": self.damage,
            "slip_stored_at": if self.slip_at_events { "the node's recorded slip events" } else { "each image's arrival" },
            "slip_events_unmatched": self.slip_events_unmatched,
            "slip_results_differ": self.slip_results_differ,
            "warnings": self.warnings,
            "fault_events": self.fault_events.iter().map(|e| json!({
                "t_s": e.t,
                "pathway": e.pathway.as_str(),
                "cause": e.cause.names().collect::<Vec<_>>(),
                "raised": e.raised,
            })).collect::<Vec<_>>(),
            "comparison_with_recorded": {
                "commands": c.commands,
                "max_command_diff_rad_s": c.max_command_diff,
                "diagnostics": c.diagnostics,
                "max_diagnostics_diff": c.max_diagnostics_diff,
                "mismatched": c.mismatched,
                "fault_bits_differ": c.fault_bits_differ,
            },
        })
    }

    /// Writes `timeseries.csv`, `diagnostics.csv`, `ros_diagnostics.jsonl` and
    /// `summary.json` into `dir` (created); returns the files.
    pub fn write(&self, dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, RecordError> {
        std::fs::create_dir_all(dir).map_err(|error| RecordError::Io {
            path: dir.to_path_buf(),
            error,
        })?;
        let summary = serde_json::to_string_pretty(&self.summary_json()).unwrap_or_default();
        let files = [
            ("timeseries.csv", self.to_csv()),
            ("diagnostics.csv", self.diagnostics_csv()),
            ("ros_diagnostics.jsonl", self.ros_diagnostics_jsonl()),
            ("summary.json", summary + "\n"),
        ];
        let mut out = Vec::new();
        for (name, text) in files {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|error| RecordError::Io {
                path: p.clone(),
                error,
            })?;
            out.push(p);
        }
        Ok(out)
    }
}

/// The key–values of [`NODE_METADATA`] for a node of `robot` running `method` with clock
/// origin `origin_sec`; `config_toml` is the node configuration's text (empty: the default).
pub fn node_metadata(
    robot: &str,
    method: Method,
    origin_sec: i64,
    config_toml: &str,
    command_joints: &[String],
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("robot".into(), robot.to_string());
    m.insert("method".into(), method.as_str().to_string());
    m.insert("origin_sec".into(), origin_sec.to_string());
    m.insert("config_toml".into(), config_toml.to_string());
    m.insert("command_joints".into(), command_joints.join(","));
    m.insert("version".into(), env!("CARGO_PKG_VERSION").to_string());
    m
}

/// The log time (ns since the epoch) of node time `t` on a clock of origin `origin_sec`.
pub fn node_time_ns(origin_sec: i64, t: f64) -> u64 {
    origin_ns(origin_sec, t)
}
