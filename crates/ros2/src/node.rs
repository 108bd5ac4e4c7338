//! The stabilizer as a ROS 2 node: three threads around one [`NodeCore`].
//!
//! * receive: waits on the subscriptions (mio), and for each message calls the core's
//!   handler, which only checks and stores the sample; images go to the slip thread;
//! * slip: the newest image against the previous one ([`SlipTracker`], Farnebäck), the
//!   result stored in the core (a busy slip thread drops intermediate images, never the
//!   newest);
//! * control: a timer at the control rate (100 Hz) runs [`NodeCore::tick`] and publishes the
//!   command, the diagnostics and the fault names.
//!
//! With [`RunOptions::record`] each thread also hands what it receives, stores or publishes to
//! a [`crate::record::Recorder`] (never waiting on it; see [`crate::record`]).
//!
//! The node clock is the system clock (stamps must be too), counted from a whole second
//! `origin_sec` at start so that f64 times keep nanosecond precision. With `use_sim_time`
//! it is the simulated time of `/clock` (origin 0) and the control thread follows it
//! ([`crate::clock`]) instead of its timer; `duration_s` stays wall time.

use super::clock::{self, ClockEvent, ClockFollower};
use super::config::{NodeConfig, Reliability};
use super::core::{GrayFrame, NodeCore, SlipTracker, DIAGNOSTICS_LAYOUT};
use super::dds;
use super::msg::{
    CameraInfo, Clock, DiagnosticArray, Float64MultiArray, Image, Imu, JointState, Point, StringMsg,
};
use super::point_head_action::PointHeadAction;
use super::record::{now_ns, tap, tap_owned, RecordOptions, SlipEvent};
use super::stats::{LatencyStats, Sensor};
use crate::error::NodeError;
use gazestab_core::control::Method;
use gazestab_core::robot::{Intrinsics, Robot};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Control periods over which the node, when stopping, publishes its zero velocity command.
const STOP_TICKS: usize = 10;

/// Options of [`run`] beside `node.toml`.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Stop after this many seconds (`None`: until `stop` is set).
    pub duration_s: Option<f64>,
    /// Print the latency statistics every this many seconds (and at the end).
    pub stats_every_s: Option<f64>,
    /// Record every message received and published to this MCAP file (`--record`).
    pub record: Option<RecordOptions>,
}

/// Seconds since the Unix epoch, now.
pub fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// The newest image not yet taken by the slip thread, with its arrival instant.
type PendingImage = Arc<(Mutex<Option<(GrayFrame, Instant)>>, Condvar)>;

struct Shared {
    core: NodeCore,
    stats: LatencyStats,
    joint_state_rx: Option<Instant>,
}

/// Phase correction (s) of a timer whose next tick is `next`, towards `anchor` + k·period:
/// the signed distance to the nearest such instant, times `gain`.
pub fn phase_error(next: Instant, anchor: Instant, period: Duration) -> f64 {
    let p = period.as_secs_f64();
    let d = if next >= anchor {
        (next - anchor).as_secs_f64()
    } else {
        -(anchor - next).as_secs_f64()
    };
    let e = d.rem_euclid(p);
    if e > 0.5 * p {
        e - p
    } else {
        e
    }
}

fn lock(m: &Mutex<Shared>) -> MutexGuard<'_, Shared> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Runs the node until `stop` is set or the duration has passed; returns the latency
/// statistics. Errors (bad configuration, DDS set-up) come before anything runs.
pub fn run(
    robot: &Robot,
    method: Method,
    config: &NodeConfig,
    options: &RunOptions,
    stop: Arc<AtomicBool>,
) -> Result<LatencyStats, NodeError> {
    let origin_sec = if config.use_sim_time {
        0
    } else {
        unix_now().floor() as i64
    };
    let core = NodeCore::new(robot, method, config, origin_sec)?;
    let mut tracker = SlipTracker::new(robot, config.slip.downscale)?;
    let command_names = core.command_joint_names();
    let (command_labels, n_command) = (command_names.join(","), command_names.len());
    let mut node = dds::node(config.domain_id, "gazestab")?;
    let t = &config.topics;
    let topic_camera_info = t.camera_info.clone();
    let q = &config.qos;
    let sensor_qos = dds::qos(q.sensors, q.depth, false);
    let image_qos = dds::qos(q.sensors, 2, false);
    let cmd_qos = dds::qos(q.commands, q.depth, false);
    let latched = dds::qos(q.commands, 1, true);
    let sub_js =
        dds::subscription::<JointState>(&mut node, &t.joint_states, JointState::TYPE, &sensor_qos)?;
    let sub_imu = dds::subscription::<Imu>(&mut node, &t.imu, Imu::TYPE, &sensor_qos)?;
    let sub_img = dds::subscription::<Image>(&mut node, &t.image, Image::TYPE, &image_qos)?;
    let sub_info =
        dds::subscription::<CameraInfo>(&mut node, &t.camera_info, CameraInfo::TYPE, &image_qos)?;
    let sub_method =
        dds::subscription::<StringMsg>(&mut node, &t.method, StringMsg::TYPE, &latched)?;
    let sub_target = dds::subscription::<Point>(&mut node, &t.target, Point::TYPE, &latched)?;
    let pub_cmd = dds::publisher::<Float64MultiArray>(
        &mut node,
        &t.command,
        Float64MultiArray::TYPE,
        &cmd_qos,
    )?;
    let pub_diag = dds::publisher::<Float64MultiArray>(
        &mut node,
        &t.diagnostics,
        Float64MultiArray::TYPE,
        &cmd_qos,
    )?;
    let pub_faults = dds::publisher::<StringMsg>(&mut node, &t.faults, StringMsg::TYPE, &cmd_qos)?;
    // `/diagnostics` at its own low rate, always reliable (a lost status is not resent for a
    // second).
    let ros_diag_qos = dds::qos(Reliability::Reliable, q.depth, false);
    let pub_ros_diag = dds::publisher::<DiagnosticArray>(
        &mut node,
        &t.ros_diagnostics,
        DiagnosticArray::TYPE,
        &ros_diag_qos,
    )?;

    let recorder = match &options.record {
        Some(r) => Some(
            r.start(
                &robot.name,
                method,
                origin_sec,
                &command_names,
                config.use_sim_time,
            )
            .map_err(|e| NodeError::Record(e.to_string()))?,
        ),
        None => None,
    };
    let rec = recorder.as_ref().map(|r| r.handle());

    // `/clock` as ROS publishes it: best effort, keep last.
    let mut clock_follower = match config.use_sim_time {
        true => Some(
            ClockFollower::new(dds::subscription::<Clock>(
                &mut node,
                &t.clock,
                Clock::TYPE,
                &dds::qos(Reliability::BestEffort, 1, false),
            )?)
            .map_err(NodeError::Receive)?,
        ),
        false => None,
    };

    let mut point_head = PointHeadAction::new(&mut node, robot, &config.point_head, origin_sec)?;

    let shared = Arc::new(Mutex::new(Shared {
        core,
        stats: LatencyStats::default(),
        joint_state_rx: None,
    }));
    let pending_image: PendingImage = Arc::new((Mutex::new(None), Condvar::new()));
    let start = Instant::now();
    let end = options
        .duration_s
        .map(|d| start + Duration::from_secs_f64(d.max(0.0)));

    std::thread::scope(|s| -> Result<(), NodeError> {
        // Receive thread.
        let recv = s.spawn({
            let shared = shared.clone();
            let pending = pending_image.clone();
            let stop = stop.clone();
            let (rec, topics) = (rec.clone(), t.clone());
            move || -> Result<(), String> {
                let (mut sub_js, mut sub_imu, mut sub_img) = (sub_js, sub_imu, sub_img);
                let (mut sub_method, mut sub_target) = (sub_method, sub_target);
                let mut sub_info = sub_info;
                let info_topic = topic_camera_info.as_str();
                // What the log last said about the camera info: the intrinsics in force, and
                // the last rejection (each said again only when it changes).
                let mut said: Option<Intrinsics> = None;
                let mut said_err = String::new();
                let poll = Poll::new().map_err(|e| format!("poll: {e}"))?;
                let reg = poll.registry();
                let err = |e: std::io::Error| format!("poll register: {e}");
                reg.register(&mut sub_js, Token(0), Interest::READABLE)
                    .map_err(err)?;
                reg.register(&mut sub_imu, Token(1), Interest::READABLE)
                    .map_err(err)?;
                reg.register(&mut sub_img, Token(2), Interest::READABLE)
                    .map_err(err)?;
                reg.register(&mut sub_method, Token(3), Interest::READABLE)
                    .map_err(err)?;
                reg.register(&mut sub_target, Token(4), Interest::READABLE)
                    .map_err(err)?;
                reg.register(&mut sub_info, Token(5), Interest::READABLE)
                    .map_err(err)?;
                let mut poll = poll;
                let mut events = Events::with_capacity(16);
                while !stop.load(Ordering::Relaxed) {
                    // A short timeout: edge-triggered events can be coalesced, so every
                    // reader is drained after each wake-up or timeout.
                    let _ = poll.poll(&mut events, Some(Duration::from_millis(20)));
                    for _ in 0..10_000 {
                        let mut any = false;
                        while let Some(r) = take(&sub_js, &mut any) {
                            let mut g = lock(&shared);
                            match r {
                                Some(m) => {
                                    tap(&rec, &topics.joint_states, &m);
                                    if g.core.on_joint_state(&m) {
                                        g.stats.received(Sensor::JointStates, m.header.stamp);
                                        g.joint_state_rx = Some(Instant::now());
                                    }
                                }
                                None => g.core.on_undecodable(),
                            }
                        }
                        while let Some(r) = take(&sub_imu, &mut any) {
                            let mut g = lock(&shared);
                            match r {
                                Some(m) => {
                                    tap(&rec, &topics.imu, &m);
                                    if g.core.on_imu(&m) {
                                        g.stats.received(Sensor::Imu, m.header.stamp);
                                    }
                                }
                                None => g.core.on_undecodable(),
                            }
                        }
                        while let Some(r) = take(&sub_info, &mut any) {
                            let mut g = lock(&shared);
                            match r {
                                Some(m) => {
                                    tap(&rec, &topics.camera_info, &m);
                                    match g.core.on_camera_info(&m) {
                                        Ok(_) => said_err.clear(),
                                        Err(e) if e != said_err => {
                                            eprintln!(
                                                "gazestab ros2: camera_info: ignored ({e}) from {info_topic}"
                                            );
                                            said_err = e;
                                        }
                                        Err(_) => {}
                                    }
                                }
                                None => g.core.on_undecodable(),
                            }
                            say_camera(g.core.camera_info(), &mut said, info_topic);
                        }
                        while let Some(r) = take(&sub_img, &mut any) {
                            let rx = Instant::now();
                            let frame = match r {
                                Some(m) => {
                                    let at = now_ns();
                                    let mut g = lock(&shared);
                                    let f = g.core.on_image(&m);
                                    say_camera(g.core.camera_info(), &mut said, info_topic);
                                    drop(g);
                                    // Encoded on the writer thread (1.4 ms for 640×480 rgb8).
                                    tap_owned(&rec, &topics.image, m, at);
                                    f
                                }
                                None => {
                                    lock(&shared).core.on_undecodable();
                                    None
                                }
                            };
                            if let Some(f) = frame {
                                let (m, cv) = &*pending;
                                *m.lock().unwrap_or_else(|p| p.into_inner()) = Some((f, rx));
                                cv.notify_one();
                            }
                        }
                        while let Some(r) = take(&sub_method, &mut any) {
                            let mut g = lock(&shared);
                            match r {
                                Some(m) => {
                                    tap(&rec, &topics.method, &m);
                                    match g.core.on_method(&m.data) {
                                        Ok(m) => eprintln!("gazestab ros2: method {m}"),
                                        Err(e) => eprintln!("gazestab ros2: {e}"),
                                    }
                                }
                                None => g.core.on_undecodable(),
                            }
                        }
                        while let Some(r) = take(&sub_target, &mut any) {
                            let mut g = lock(&shared);
                            match r {
                                Some(p) => {
                                    tap(&rec, &topics.target, &p);
                                    if g.core.on_target(&p) {
                                        eprintln!(
                                            "gazestab ros2: target ({:.3}, {:.3}, {:.3}) m at {:.3}",
                                            p.x, p.y, p.z, unix_now()
                                        );
                                    }
                                }
                                None => g.core.on_undecodable(),
                            }
                        }
                        if !any {
                            break;
                        }
                    }
                }
                Ok(())
            }
        });

        // Slip thread.
        let slip = s.spawn({
            let shared = shared.clone();
            let pending = pending_image.clone();
            let stop = stop.clone();
            let rec = rec.clone();
            move || {
                let (m, cv) = &*pending;
                while !stop.load(Ordering::Relaxed) {
                    let mut g = m.lock().unwrap_or_else(|p| p.into_inner());
                    if g.is_none() {
                        g = cv
                            .wait_timeout(g, Duration::from_millis(50))
                            .map(|r| r.0)
                            .unwrap_or_else(|p| p.into_inner().0);
                    }
                    let Some((frame, rx)) = g.take() else {
                        continue;
                    };
                    drop(g);
                    let stamp_s = frame.t;
                    let result = tracker.process(frame);
                    let at = now_ns();
                    let mut sh = lock(&shared);
                    let slip = SlipEvent::of(stamp_s, &result);
                    match result {
                        Ok(Some(sample)) => {
                            sh.core.push_slip(sample);
                            let origin = sh.core.origin_sec();
                            sh.stats
                                .received_at(Sensor::Image, rx, origin as f64 + stamp_s);
                        }
                        Ok(None) => {}
                        Err(_) => sh.core.on_flow_failed(),
                    }
                    drop(sh);
                    slip.record(&rec, at);
                }
            }
        });

        // Control loop on its own timer.
        let period = Duration::from_secs_f64(1.0 / config.control_rate_hz);
        let period_s = period.as_secs_f64();
        let offset = Duration::from_secs_f64(config.timing.phase_offset_s);
        let mut next = Instant::now();
        let mut next_stats = options
            .stats_every_s
            .map(|p| Instant::now() + Duration::from_secs_f64(p));
        let labels_diag = DIAGNOSTICS_LAYOUT.join(",");
        let mut failure = None;
        let sim_time = config.use_sim_time;
        // One control tick at node time `t`, its command and diagnostics published.
        let mut tick_at = |t: f64| {
            if sim_time {
                // Let the joint state of this simulated instant arrive (bounded).
                let until = Instant::now() + Duration::from_secs_f64(clock::SAMPLE_WAIT_S);
                while lock(&shared)
                    .core
                    .last_joint_state_t()
                    .is_none_or(|te| te < t - 1e-9)
                    && Instant::now() < until
                {
                    std::thread::sleep(Duration::from_micros(100));
                }
            }
            let (out, cmd, ros_diag) = {
                let mut g = lock(&shared);
                let out = g.core.tick(t);
                point_head.service(t, &mut g.core);
                let ros_diag = g.core.ros_diagnostics(t);
                if let Some(te) = g.core.last_joint_state_t().filter(|te| t - te < 1.0) {
                    g.stats.encoder_age(t - te);
                }
                let cmd = Float64MultiArray::vector(&command_labels, out.command.clone());
                (out, cmd, ros_diag)
            };
            tap(&rec, &config.topics.command, &cmd);
            if pub_cmd.publish(cmd).is_err() {
                lock(&shared).stats.publish_failed += 1;
            }
            // Stamp → command on the node clock: simulated seconds with use_sim_time.
            let now_stamp = if sim_time { t } else { unix_now() };
            lock(&shared).stats.command_sent(Instant::now(), now_stamp);
            let diag = Float64MultiArray::vector(&labels_diag, out.diagnostics);
            tap(&rec, &config.topics.diagnostics, &diag);
            let _ = pub_diag.publish(diag);
            let faults = StringMsg { data: out.faults };
            tap(&rec, &config.topics.faults, &faults);
            let _ = pub_faults.publish(faults);
            if let Some(a) = ros_diag {
                tap(&rec, &config.topics.ros_diagnostics, &a);
                let _ = pub_ros_diag.publish(a);
            }
            if let Some(ns) = next_stats {
                if Instant::now() >= ns {
                    let mut g = lock(&shared);
                    g.stats.counters = g.core.counters();
                    eprintln!("{}", g.stats.report());
                    next_stats = options
                        .stats_every_s
                        .map(|p| Instant::now() + Duration::from_secs_f64(p));
                }
            }
        };
        let keep_going = || {
            !stop.load(Ordering::Relaxed)
                && end.is_none_or(|e| Instant::now() < e)
                && !recv.is_finished()
        };
        if let Some(follower) = clock_follower.as_mut() {
            let clock_topic = config.topics.clock.as_str();
            clock::follow(
                follower,
                config.control_rate_hz,
                keep_going,
                &mut tick_at,
                |e| {
                    match e {
                    ClockEvent::Started { ns } => eprintln!(
                        "gazestab ros2: first {clock_topic} at {:.9} s: control ticks on simulated time",
                        clock::ns_to_secs(ns)
                    ),
                    ClockEvent::Backwards { from_ns, to_ns } => {
                        eprintln!(
                            "gazestab ros2: warning: {clock_topic} went back from {:.3} s to {:.3} s: controller restarted",
                            clock::ns_to_secs(from_ns),
                            clock::ns_to_secs(to_ns)
                        );
                        lock(&shared).core.on_clock_reset();
                    }
                    ClockEvent::Missing {
                        silent_s,
                        last,
                        first,
                    } => {
                        if first {
                            eprintln!(
                                "gazestab ros2: no {clock_topic} for {silent_s:.1} s (use_sim_time): no control ticks; zero velocity command sent"
                            );
                            let rest =
                                Float64MultiArray::vector(&command_labels, vec![0.0; n_command]);
                            let _ = pub_cmd.publish(rest);
                        }
                        let _ = pub_faults.publish(StringMsg {
                            data: clock::CLOCK_MISSING.into(),
                        });
                        let _ = pub_ros_diag.publish(clock::clock_missing_diagnostics(
                            &robot.name,
                            clock_topic,
                            silent_s,
                            last,
                        ));
                    }
                    ClockEvent::Resumed => {
                        eprintln!("gazestab ros2: {clock_topic} back, control resumed")
                    }
                }
                },
            );
        }
        while clock_follower.is_none() && keep_going() {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            next += period;
            if Instant::now() > next + period {
                next = Instant::now() + period; // fell behind: skip, do not burst
            }
            if config.timing.phase_lock {
                let rx = lock(&shared).joint_state_rx;
                if let Some(rx) = rx.filter(|rx| rx.elapsed() < 3 * period) {
                    let anchor = rx + offset;
                    let e = phase_error(next, anchor, period);
                    // Slew by half the error (at most a quarter period) per tick.
                    let c = (0.5 * e).clamp(-0.25 * period_s, 0.25 * period_s);
                    next = if c >= 0.0 {
                        next - Duration::from_secs_f64(c)
                    } else {
                        next + Duration::from_secs_f64(-c)
                    };
                }
            }
            tick_at(unix_now() - origin_sec as f64);
        }
        // Leave the joints at rest: a velocity controller keeps its last command. Repeated
        // over STOP_TICKS control periods, so that a best-effort command topic cannot lose it
        // and a reliable one has time to deliver it before the participant goes away.
        let mut sent = 0;
        for _ in 0..STOP_TICKS {
            let rest = Float64MultiArray::vector(&command_labels, vec![0.0; n_command]);
            tap(&rec, &config.topics.command, &rest);
            if pub_cmd.publish(rest).is_ok() {
                sent += 1;
            } else {
                lock(&shared).stats.publish_failed += 1;
            }
            std::thread::sleep(period);
        }
        if sent > 0 {
            eprintln!("gazestab ros2: zero velocity command sent");
        }
        stop.store(true, Ordering::Relaxed);
        pending_image.1.notify_all();
        match recv.join() {
            Ok(Err(e)) => failure = Some(e),
            Err(_) => failure = Some("receive thread panicked".into()),
            Ok(Ok(())) => {}
        }
        if slip.join().is_err() {
            failure = Some("slip thread panicked".into());
        }
        failure.map_or(Ok(()), |m| Err(NodeError::Receive(m)))
    })?;
    drop(node);
    drop(rec);
    if let Some(r) = recorder {
        let path = r.path().display().to_string();
        let s = r.finish().map_err(|e| NodeError::Record(e.to_string()))?;
        eprintln!(
            "gazestab ros2: recorded {} messages to {path}, {} dropped{}",
            s.written,
            s.dropped,
            if s.dropped > 0 {
                " (the writer fell behind: the recording has gaps)"
            } else {
                ""
            }
        );
    }
    let g = lock(&shared);
    let mut stats = g.stats.clone();
    stats.counters = g.core.counters();
    Ok(stats)
}

/// Logs the intrinsics in force for the slip when they differ from what was last said.
fn say_camera(now: Option<Intrinsics>, said: &mut Option<Intrinsics>, topic: &str) {
    if now == *said {
        return;
    }
    match now {
        Some(c) => eprintln!(
            "gazestab ros2: camera_info: using K fx {} fy {} cx {} cy {} ({}x{}) from {topic}",
            c.fx, c.fy, c.cx, c.cy, c.width, c.height
        ),
        None => eprintln!(
            "gazestab ros2: camera_info: images no longer {}x{}, back to the configured intrinsics",
            said.map_or(0, |c| c.width),
            said.map_or(0, |c| c.height)
        ),
    }
    *said = now;
}

/// Takes one message: `None` when there is none, `Some(None)` for an undecodable one.
fn take<M: serde::de::DeserializeOwned + 'static>(
    sub: &ros2_client::dds::Subscription<M>,
    any: &mut bool,
) -> Option<Option<M>> {
    match sub.take() {
        Ok(Some((m, _))) => {
            *any = true;
            Some(Some(m))
        }
        Ok(None) => None,
        Err(_) => {
            *any = true;
            Some(None)
        }
    }
}
