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

    const NAMES: [(Faults, &'static str); 12] = [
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
