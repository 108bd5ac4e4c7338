//! Fault flags reported with every control step.

crate::flag_set! {
    /// A set of faults (bit flags). Each disables only the pathway it concerns.
    pub struct Faults {
        /// No encoder sample yet, or the latest is too old: every pathway off, command zero.
        const ENCODER_STALE = 1 << 0, "encoder_stale";
        /// Encoder sample with NaN or infinite values, or of the wrong length: command zero.
        const ENCODER_INVALID = 1 << 1, "encoder_invalid";
        /// No gyro sample yet, or the latest is too old: VOR off.
        const GYRO_STALE = 1 << 2, "gyro_stale";
        /// Gyro sample with NaN or infinite values: VOR off.
        const GYRO_INVALID = 1 << 3, "gyro_invalid";
        /// No slip sample yet, or the latest is too old: OKR off.
        const SLIP_STALE = 1 << 4, "slip_stale";
        /// Slip sample with NaN or infinite values or bad frame times: OKR off.
        const SLIP_INVALID = 1 << 5, "slip_invalid";
        /// Slip confidence below the threshold: OKR off.
        const SLIP_LOW_CONFIDENCE = 1 << 6, "slip_low_confidence";
        /// The IK could not be solved: IK off.
        const IK_FAILED = 1 << 7, "ik_failed";
        /// The eye joints cannot produce the reflexes' rotation (gimbal lock): reflexes off.
        const EYES_SINGULAR = 1 << 8, "eyes_singular";
        /// The command was scaled down to the velocity limits (information, not a failure).
        const SATURATED = 1 << 9, "saturated";
        /// A joint's command was limited so it does not pass its position limit (information).
        const POSITION_LIMITED = 1 << 10, "position_limited";
        /// A sample's time went backwards and was ignored.
        const TIME_BACKWARDS = 1 << 11, "time_backwards";
        /// The gyro repeated the same reading for longer than `gyro_frozen_time`: VOR off.
        const GYRO_FROZEN = 1 << 12, "gyro_frozen";
        /// A gyro reading beyond `gyro_max_rate` or jumping by more than `gyro_max_jump`: VOR
        /// off.
        const GYRO_SPIKE = 1 << 13, "gyro_spike";
        /// A slip sample arrived later than `slip_max_latency` after its second frame: OKR off.
        const SLIP_LATE = 1 << 14, "slip_late";
        /// A slip sample spans more than 1.5 frame intervals (frames were dropped). It is still
        /// a valid mean over its interval, so the OKR keeps it (information).
        const FRAMES_DROPPED = 1 << 15, "frames_dropped";
        /// An encoder moved farther in one sample than its velocity limit allows: command zero.
        const ENCODER_JUMP = 1 << 16, "encoder_jump";
        /// A pathway is healthy again but waits `recovery_time` before it is trusted.
        const RECOVERING = 1 << 17, "recovering";
    }
}

impl Faults {
    /// Flags that are information, not failures.
    pub const INFORMATION: Faults = Faults((1 << 9) | (1 << 10) | (1 << 15));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_and_printed_names_are_stable() {
        assert_eq!(Faults::ENCODER_STALE.0, 1);
        assert_eq!(Faults::RECOVERING.0, 1 << 17);
        assert_eq!(Faults::NAMES.len(), 18);
        for (i, (f, _)) in Faults::NAMES.iter().enumerate() {
            assert_eq!(f.0, 1 << i);
        }
        assert_eq!(
            Faults::INFORMATION,
            Faults::SATURATED | Faults::POSITION_LIMITED | Faults::FRAMES_DROPPED
        );
        let f = Faults::GYRO_STALE | Faults::SLIP_LATE;
        assert_eq!(f.to_string(), "gyro_stale|slip_late");
        assert_eq!(Faults::NONE.to_string(), "none");
        assert!(f.intersects(Faults::SLIP_LATE) && !f.intersects(Faults::INFORMATION));
    }
}
