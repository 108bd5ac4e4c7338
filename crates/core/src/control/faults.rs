//! Fault flags reported with every control step.

use std::fmt;

/// A set of faults (bit flags). Each disables only the pathway it concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Faults(pub u32);

impl Faults {
    /// No encoder sample yet, or the latest is too old: every pathway off, command zero.
    pub const ENCODER_STALE: Faults = Faults(1 << 0);
    /// Encoder sample with NaN or infinite values, or of the wrong length: command zero.
    pub const ENCODER_INVALID: Faults = Faults(1 << 1);
    /// No gyro sample yet, or the latest is too old: VOR off.
    pub const GYRO_STALE: Faults = Faults(1 << 2);
    /// Gyro sample with NaN or infinite values: VOR off.
    pub const GYRO_INVALID: Faults = Faults(1 << 3);
    /// No slip sample yet, or the latest is too old: OKR off.
    pub const SLIP_STALE: Faults = Faults(1 << 4);
    /// Slip sample with NaN or infinite values or bad frame times: OKR off.
    pub const SLIP_INVALID: Faults = Faults(1 << 5);
    /// Slip confidence below the threshold: OKR off.
    pub const SLIP_LOW_CONFIDENCE: Faults = Faults(1 << 6);
    /// The IK could not be solved: IK off.
    pub const IK_FAILED: Faults = Faults(1 << 7);
    /// The eye joints cannot produce the reflexes' rotation (gimbal lock): reflexes off.
    pub const EYES_SINGULAR: Faults = Faults(1 << 8);
    /// The command was scaled down to the velocity limits (information, not a failure).
    pub const SATURATED: Faults = Faults(1 << 9);
    /// A joint's command was limited so it does not pass its position limit (information).
    pub const POSITION_LIMITED: Faults = Faults(1 << 10);
    /// A sample's time went backwards and was ignored.
    pub const TIME_BACKWARDS: Faults = Faults(1 << 11);
    /// The gyro repeated the same reading for longer than `gyro_frozen_time`: VOR off.
    pub const GYRO_FROZEN: Faults = Faults(1 << 12);
    /// A gyro reading beyond `gyro_max_rate` or jumping by more than `gyro_max_jump`: VOR off.
    pub const GYRO_SPIKE: Faults = Faults(1 << 13);
    /// A slip sample arrived later than `slip_max_latency` after its second frame: OKR off.
    pub const SLIP_LATE: Faults = Faults(1 << 14);
    /// A slip sample spans more than 1.5 frame intervals (frames were dropped). It is still a
    /// valid mean over its interval, so the OKR keeps it (information).
    pub const FRAMES_DROPPED: Faults = Faults(1 << 15);
    /// An encoder moved farther in one sample than its velocity limit allows: command zero.
    pub const ENCODER_JUMP: Faults = Faults(1 << 16);
    /// A pathway is healthy again but waits `recovery_time` before it is trusted.
    pub const RECOVERING: Faults = Faults(1 << 17);

    const NAMES: [(Faults, &'static str); 18] = [
        (Faults::ENCODER_STALE, "encoder_stale"),
        (Faults::ENCODER_INVALID, "encoder_invalid"),
        (Faults::GYRO_STALE, "gyro_stale"),
        (Faults::GYRO_INVALID, "gyro_invalid"),
        (Faults::SLIP_STALE, "slip_stale"),
        (Faults::SLIP_INVALID, "slip_invalid"),
        (Faults::SLIP_LOW_CONFIDENCE, "slip_low_confidence"),
        (Faults::IK_FAILED, "ik_failed"),
        (Faults::EYES_SINGULAR, "eyes_singular"),
        (Faults::SATURATED, "saturated"),
        (Faults::POSITION_LIMITED, "position_limited"),
        (Faults::TIME_BACKWARDS, "time_backwards"),
        (Faults::GYRO_FROZEN, "gyro_frozen"),
        (Faults::GYRO_SPIKE, "gyro_spike"),
        (Faults::SLIP_LATE, "slip_late"),
        (Faults::FRAMES_DROPPED, "frames_dropped"),
        (Faults::ENCODER_JUMP, "encoder_jump"),
        (Faults::RECOVERING, "recovering"),
    ];

    /// The empty set.
    pub const NONE: Faults = Faults(0);

    /// True if every flag of `other` is set.
    pub fn contains(self, other: Faults) -> bool {
        self.0 & other.0 == other.0
    }

    /// Sets the flags of `other`.
    pub fn insert(&mut self, other: Faults) {
        self.0 |= other.0;
    }

    /// The flags of `self` that are not in `other`.
    pub fn without(self, other: Faults) -> Faults {
        Faults(self.0 & !other.0)
    }

    /// True if any flag of `other` is set.
    pub fn intersects(self, other: Faults) -> bool {
        self.0 & other.0 != 0
    }

    /// Flags that are information, not failures.
    pub const INFORMATION: Faults = Faults((1 << 9) | (1 << 10) | (1 << 15));

    /// True when no flag is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The names of the set flags.
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        Faults::NAMES
            .into_iter()
            .filter(move |(f, _)| self.contains(*f))
            .map(|(_, n)| n)
    }
}

impl fmt::Display for Faults {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for n in self.names() {
            if !first {
                f.write_str("|")?;
            }
            f.write_str(n)?;
            first = false;
        }
        if first {
            f.write_str("none")?;
        }
        Ok(())
    }
}
