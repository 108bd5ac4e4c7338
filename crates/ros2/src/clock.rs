//! Simulated time (`use_sim_time`): the node follows `rosgraph_msgs/Clock` on `/clock`
//! instead of the system clock, as a ROS 2 node with `use_sim_time:=true` does.
//!
//! * Node time is the simulated time itself (the node clock's origin is 0): every stamp in
//!   and out, the sensor timeouts and ages, and the ticks are on it.
//! * The control timer ([`SimTimer`]) fires whenever the simulated time passes its next
//!   period: its first tick at the first `/clock` received, then every period after it on
//!   that grid, in nanoseconds (no drift). A clock that jumped forward over several periods
//!   runs the ticks it passed, at their own times, at most [`MAX_CATCH_UP`] of them (the
//!   older ones are skipped and counted); a repeated time runs none.
//! * A clock that goes back (a simulator reset or a restarted simulator) restarts the timer
//!   at the new time; the node restarts its controller (as for a sensor whose stamps jumped
//!   back, the `clock_reset` fault) and logs a warning. Never a panic.
//! * No `/clock`, no tick: a silent clock stops the controller. After [`CLOCK_SILENT_S`] of
//!   wall time without a new clock the node publishes its zero velocity command, reports
//!   `clock_missing` on the faults topic and an ERROR status `gazestab: clock` on
//!   `/diagnostics` (both once per wall second while silent) and logs it once.

use super::msg::{Clock, DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time, TypeName};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::dds::Subscription;
use std::time::Duration;

/// Most control ticks run for one `/clock` message that jumped over several periods (0.1 s
/// of simulated time at 100 Hz): the newest ones; a longer jump skips the older periods.
pub const MAX_CATCH_UP: u32 = 10;

/// Wall-clock seconds without a new `/clock` after which the clock is reported missing.
pub const CLOCK_SILENT_S: f64 = 1.0;

/// The longest wall time a tick at simulated time `t` waits for the joint state stamped `t`
/// (a simulator publishes a step's samples and its clock together; on separate topics the
/// clock can overtake them). A clock faster than the joint states costs each tick this wait.
pub const SAMPLE_WAIT_S: f64 = 0.002;

/// The fault name of a missing clock on the faults topic.
pub const CLOCK_MISSING: &str = "clock_missing";

/// What a `/clock` message asks of the control timer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockStep {
    /// The simulated time has not reached the next tick (or did not advance).
    Wait,
    /// Run `count` ticks at `first_ns`, `first_ns + period`, … (ns of simulated time);
    /// `skipped` older periods passed by the jump were not run.
    Ticks {
        /// Time of the first tick (ns).
        first_ns: i64,
        /// Ticks to run, 1 ..= [`MAX_CATCH_UP`].
        count: u32,
        /// Periods skipped before the first.
        skipped: u64,
    },
    /// The clock went back from `from_ns` to `to_ns`: the timer restarted, its next tick at
    /// `to_ns` + one period.
    Backwards {
        /// The newest time before (ns).
        from_ns: i64,
        /// The new time (ns).
        to_ns: i64,
    },
}

/// The control timer on simulated time. Transport-free; see the module documentation.
#[derive(Debug, Clone)]
pub struct SimTimer {
    period_ns: i64,
    next_ns: Option<i64>,
    last_ns: Option<i64>,
    skipped: u64,
}

impl SimTimer {
    /// A timer at `rate_hz` (the configuration checks it: 1 to 10 000 Hz; anything else is
    /// taken as 100 Hz).
    pub fn new(rate_hz: f64) -> SimTimer {
        let rate = if rate_hz.is_finite() && (1.0..=10_000.0).contains(&rate_hz) {
            rate_hz
        } else {
            100.0
        };
        SimTimer {
            period_ns: (1e9 / rate).round() as i64,
            next_ns: None,
            last_ns: None,
            skipped: 0,
        }
    }

    /// The period (ns).
    pub fn period_ns(&self) -> i64 {
        self.period_ns
    }

    /// The newest simulated time received (ns), if any.
    pub fn now_ns(&self) -> Option<i64> {
        self.last_ns
    }

    /// Periods skipped so far by jumps longer than [`MAX_CATCH_UP`] periods.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// A `/clock` message at `now_ns` (ns of simulated time).
    pub fn on_clock(&mut self, now_ns: i64) -> ClockStep {
        let p = self.period_ns;
        if let Some(last) = self.last_ns {
            if now_ns < last {
                self.last_ns = Some(now_ns);
                self.next_ns = Some(now_ns.saturating_add(p));
                return ClockStep::Backwards {
                    from_ns: last,
                    to_ns: now_ns,
                };
            }
        }
        self.last_ns = Some(now_ns);
        let next = self.next_ns.unwrap_or(now_ns);
        if now_ns < next {
            return ClockStep::Wait;
        }
        // Periods passed: next, next + p, …, ≤ now.
        let due = ((now_ns as i128 - next as i128) / p as i128 + 1).min(u64::MAX as i128) as u64;
        let count = due.min(MAX_CATCH_UP as u64);
        let skipped = due - count;
        self.skipped += skipped;
        let advance = i64::try_from(due).unwrap_or(i64::MAX).saturating_mul(p);
        self.next_ns = Some(next.saturating_add(advance));
        ClockStep::Ticks {
            first_ns: next
                .saturating_add(i64::try_from(skipped).unwrap_or(i64::MAX).saturating_mul(p)),
            count: count as u32,
            skipped,
        }
    }
}

/// Nanoseconds of a `builtin_interfaces/Time` (`None` for a bad `nanosec`).
pub fn time_ns(t: Time) -> Option<i64> {
    (t.nanosec < 1_000_000_000).then(|| t.sec as i64 * 1_000_000_000 + t.nanosec as i64)
}

/// Seconds of `ns` nanoseconds, computed as [`Time::secs_since`] computes a stamp (whole
/// seconds plus nanoseconds), so that a tick and a sample of the same instant agree exactly.
pub fn ns_to_secs(ns: i64) -> f64 {
    ns.div_euclid(1_000_000_000) as f64 + ns.rem_euclid(1_000_000_000) as f64 * 1e-9
}

/// The `/diagnostics` array said while the clock is missing: one ERROR status
/// `gazestab: clock` with the silence's length and the last simulated time seen.
pub fn clock_missing_diagnostics(
    hardware_id: &str,
    topic: &str,
    silent_s: f64,
    last: Option<Time>,
) -> DiagnosticArray {
    let last_s = last.and_then(|t| t.to_secs());
    DiagnosticArray {
        header: Header {
            stamp: last.unwrap_or_default(),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::ERROR,
            name: "gazestab: clock".into(),
            message: format!(
                "use_sim_time and no {topic} for {silent_s:.1} s: control stopped, zero command sent"
            ),
            hardware_id: hardware_id.to_string(),
            values: vec![
                KeyValue {
                    key: "faults".into(),
                    value: CLOCK_MISSING.into(),
                },
                KeyValue {
                    key: "silent_s".into(),
                    value: format!("{silent_s:.3}"),
                },
                KeyValue {
                    key: "last_sim_time_s".into(),
                    value: last_s.map_or("none".into(), |s| format!("{s:.9}")),
                },
            ],
        }],
    }
}

/// The node's `/clock` subscription with its own poll, read by the control thread.
pub struct ClockFollower {
    sub: Subscription<Clock>,
    poll: Poll,
    events: Events,
    /// Messages that could not be decoded.
    pub undecodable: u64,
    /// Messages with a bad `nanosec`.
    pub malformed: u64,
}

impl ClockFollower {
    /// The type of `/clock`.
    pub const TYPE: TypeName = Clock::TYPE;

    /// Follows `sub`.
    pub fn new(mut sub: Subscription<Clock>) -> Result<ClockFollower, String> {
        let poll = Poll::new().map_err(|e| format!("poll: {e}"))?;
        poll.registry()
            .register(&mut sub, Token(0), Interest::READABLE)
            .map_err(|e| format!("poll register: {e}"))?;
        Ok(ClockFollower {
            sub,
            poll,
            events: Events::with_capacity(4),
            undecodable: 0,
            malformed: 0,
        })
    }

    /// Waits at most `timeout` for clock messages; returns them all in arrival order into
    /// `out` (cleared first; usually one). Each is a simulated time in ns.
    pub fn wait(&mut self, timeout: Duration, out: &mut Vec<(i64, Time)>) {
        out.clear();
        self.drain(out);
        if !out.is_empty() {
            return;
        }
        // Short polls: a readiness event can be coalesced with an earlier one.
        let end = std::time::Instant::now() + timeout;
        loop {
            let _ = self
                .poll
                .poll(&mut self.events, Some(Duration::from_millis(1)));
            self.drain(out);
            if !out.is_empty() || std::time::Instant::now() >= end {
                return;
            }
        }
    }

    fn drain(&mut self, out: &mut Vec<(i64, Time)>) {
        for _ in 0..10_000 {
            match self.sub.take() {
                Ok(Some((m, _))) => match time_ns(m.clock) {
                    Some(ns) => out.push((ns, m.clock)),
                    None => self.malformed += 1,
                },
                Ok(None) => return,
                Err(_) => self.undecodable += 1,
            }
        }
    }
}

/// What [`follow`] tells the node beside its ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClockEvent {
    /// The first `/clock` (ns): the first tick is at it.
    Started {
        /// Its time (ns).
        ns: i64,
    },
    /// The clock went back (ns): restart the controller, warn.
    Backwards {
        /// The newest time before (ns).
        from_ns: i64,
        /// The new time (ns).
        to_ns: i64,
    },
    /// The clock has been silent for `silent_s` wall seconds (said once per wall second
    /// while silent; `first` on the first of a silence).
    Missing {
        /// Wall seconds since the last new clock (or since the start).
        silent_s: f64,
        /// The newest simulated time received, if any.
        last: Option<Time>,
        /// The first report of this silence.
        first: bool,
    },
    /// The clock came back after a reported silence.
    Resumed,
}

/// The control loop on simulated time: waits on `/clock`, calls `tick(t)` (t in simulated
/// seconds) for each tick [`SimTimer`] asks for and `event` for a backwards jump, a silence
/// and its end; returns when `keep_going` says no (checked at least every 20 ms of wall
/// time).
pub fn follow(
    follower: &mut ClockFollower,
    rate_hz: f64,
    keep_going: impl Fn() -> bool,
    mut tick: impl FnMut(f64),
    mut event: impl FnMut(ClockEvent),
) {
    let mut timer = SimTimer::new(rate_hz);
    let mut got = Vec::with_capacity(8);
    let mut last_new = std::time::Instant::now();
    let mut last_time: Option<Time> = None;
    let mut next_missing = CLOCK_SILENT_S;
    let mut missing = false;
    while keep_going() {
        follower.wait(Duration::from_millis(20), &mut got);
        for &(ns, time) in &got {
            if timer.now_ns().is_none() {
                event(ClockEvent::Started { ns });
            }
            let advanced = timer.now_ns().is_none_or(|n| ns != n);
            if advanced {
                last_new = std::time::Instant::now();
                last_time = Some(time);
                next_missing = CLOCK_SILENT_S;
                if missing {
                    missing = false;
                    event(ClockEvent::Resumed);
                }
            }
            match timer.on_clock(ns) {
                ClockStep::Wait => {}
                ClockStep::Backwards { from_ns, to_ns } => {
                    event(ClockEvent::Backwards { from_ns, to_ns })
                }
                ClockStep::Ticks {
                    first_ns, count, ..
                } => {
                    for k in 0..count as i64 {
                        let t_ns = first_ns.saturating_add(k.saturating_mul(timer.period_ns()));
                        tick(ns_to_secs(t_ns));
                    }
                }
            }
        }
        let silent_s = last_new.elapsed().as_secs_f64();
        if silent_s >= next_missing {
            event(ClockEvent::Missing {
                silent_s,
                last: last_time,
                first: !missing,
            });
            missing = true;
            next_missing = silent_s.floor() + 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    #[test]
    fn ticks_follow_the_simulated_time_on_a_100_hz_grid() {
        let mut t = SimTimer::new(100.0);
        assert_eq!(t.period_ns(), 10 * MS);
        // The first clock ticks at once.
        assert_eq!(
            t.on_clock(5 * MS),
            ClockStep::Ticks {
                first_ns: 5 * MS,
                count: 1,
                skipped: 0
            }
        );
        // A Gazebo-like 1 kHz clock: one tick every 10 messages, on the grid 5, 15, 25 ms.
        let mut ticks = Vec::new();
        for k in 6..=40 {
            if let ClockStep::Ticks {
                first_ns, count, ..
            } = t.on_clock(k * MS)
            {
                assert_eq!(count, 1);
                ticks.push(first_ns / MS);
            }
        }
        assert_eq!(ticks, [15, 25, 35]);
        // A repeated time (a paused simulator) runs nothing.
        assert_eq!(t.on_clock(40 * MS), ClockStep::Wait);
        assert_eq!(t.now_ns(), Some(40 * MS));
    }

    #[test]
    fn a_jump_forward_runs_the_periods_it_passed_up_to_the_limit() {
        let mut t = SimTimer::new(100.0);
        t.on_clock(0);
        // 35 ms later: the ticks of 10, 20 and 30 ms.
        assert_eq!(
            t.on_clock(35 * MS),
            ClockStep::Ticks {
                first_ns: 10 * MS,
                count: 3,
                skipped: 0
            }
        );
        assert_eq!(t.on_clock(39 * MS), ClockStep::Wait);
        // 2 s later: 200 periods passed (40 … 2030 ms); the newest 10 run.
        match t.on_clock(2035 * MS) {
            ClockStep::Ticks {
                first_ns,
                count,
                skipped,
            } => {
                assert_eq!(count, MAX_CATCH_UP);
                assert_eq!(skipped, 200 - MAX_CATCH_UP as u64);
                assert_eq!(first_ns, 2030 * MS - 9 * 10 * MS);
            }
            s => panic!("{s:?}"),
        }
        assert_eq!(t.skipped(), 190);
        // The grid goes on.
        assert_eq!(
            t.on_clock(2040 * MS),
            ClockStep::Ticks {
                first_ns: 2040 * MS,
                count: 1,
                skipped: 0
            }
        );
    }

    #[test]
    fn a_backwards_jump_restarts_the_timer_at_the_new_time() {
        let mut t = SimTimer::new(100.0);
        t.on_clock(100 * MS);
        t.on_clock(110 * MS);
        assert_eq!(
            t.on_clock(3 * MS),
            ClockStep::Backwards {
                from_ns: 110 * MS,
                to_ns: 3 * MS
            }
        );
        assert_eq!(t.on_clock(12 * MS), ClockStep::Wait);
        assert_eq!(
            t.on_clock(13 * MS),
            ClockStep::Ticks {
                first_ns: 13 * MS,
                count: 1,
                skipped: 0
            }
        );
    }

    #[test]
    fn extreme_times_and_bad_rates_do_not_panic() {
        let mut t = SimTimer::new(f64::NAN);
        assert_eq!(t.period_ns(), 10 * MS);
        for ns in [i64::MIN, 0, i64::MAX, i64::MAX, 0, i64::MIN, -5, i64::MAX] {
            match t.on_clock(ns) {
                ClockStep::Ticks { count, .. } => assert!((1..=MAX_CATCH_UP).contains(&count)),
                ClockStep::Wait | ClockStep::Backwards { .. } => {}
            }
        }
        assert_eq!(time_ns(Time { sec: 2, nanosec: 5 }), Some(2_000_000_005));
        assert_eq!(
            time_ns(Time {
                sec: 2,
                nanosec: 1_000_000_000
            }),
            None
        );
        assert_eq!(
            time_ns(Time {
                sec: i32::MIN,
                nanosec: 0
            }),
            Some(i32::MIN as i64 * 1_000_000_000)
        );
    }

    #[test]
    fn tick_times_equal_the_stamps_of_the_same_instant() {
        for (sec, nanosec) in [
            (0, 10_000_000),
            (12, 345_678_901),
            (1_700_000_000, 999_999_999),
        ] {
            let t = Time { sec, nanosec };
            assert_eq!(ns_to_secs(time_ns(t).unwrap()), t.secs_since(0).unwrap());
        }
    }

    #[test]
    fn the_missing_clock_status_is_an_error_naming_the_topic() {
        let a = clock_missing_diagnostics("armar3", "/clock", 2.5, Time::from_secs(12.0));
        let s = &a.status[0];
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert!(
            s.message.contains("/clock") && s.message.contains("2.5"),
            "{}",
            s.message
        );
        assert_eq!(s.value("faults"), Some(CLOCK_MISSING));
        assert_eq!(s.value("last_sim_time_s"), Some("12.000000000"));
        assert_eq!(a.header.stamp.sec, 12);
    }
}
