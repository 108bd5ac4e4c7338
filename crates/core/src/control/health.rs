//! Health of each input pathway, with hysteresis, and a log of fault events.
//!
//! A pathway (encoders, gyro, slip) is disabled as soon as a fault is detected and trusted
//! again only after it has been healthy for `recovery_time`: a flickering sensor cannot
//! switch a reflex on and off at the control rate.

use super::faults::Faults;

/// Which input a fault concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Pathway {
    /// Joint encoders: every block.
    Encoders,
    /// The gyroscope: the VOR.
    Gyro,
    /// The retinal slip: the OKR.
    Slip,
}

impl Pathway {
    /// Lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Pathway::Encoders => "encoders",
            Pathway::Gyro => "gyro",
            Pathway::Slip => "slip",
        }
    }
}

/// A pathway turned off (`raised`) or back on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultEvent {
    /// Control time of the change (s).
    pub t: f64,
    /// The pathway.
    pub pathway: Pathway,
    /// The causes when raised; the causes that had been active when cleared.
    pub cause: Faults,
    /// True when the pathway was disabled, false when re-enabled.
    pub raised: bool,
}

/// Capacity of the fault log; older events are overwritten.
pub const FAULT_LOG_LEN: usize = 256;

/// A fixed-capacity log of fault events (no allocation).
#[derive(Debug, Clone)]
pub struct FaultLog {
    events: [Option<FaultEvent>; FAULT_LOG_LEN],
    next: usize,
    total: u64,
}

impl Default for FaultLog {
    fn default() -> Self {
        FaultLog {
            events: [None; FAULT_LOG_LEN],
            next: 0,
            total: 0,
        }
    }
}

impl FaultLog {
    fn push(&mut self, e: FaultEvent) {
        self.events[self.next] = Some(e);
        self.next = (self.next + 1) % FAULT_LOG_LEN;
        self.total += 1;
    }

    /// Events ever logged (including overwritten ones).
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The stored events, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &FaultEvent> {
        let (a, b) = self.events.split_at(self.next);
        b.iter().chain(a.iter()).filter_map(|e| e.as_ref())
    }
}

/// The health state machine of one pathway.
#[derive(Debug, Clone, Copy)]
pub struct Health {
    pathway: Pathway,
    active: bool,
    causes: Faults,
    last_bad: f64,
}

impl Health {
    /// A pathway that starts disabled until its first healthy input.
    pub fn new(pathway: Pathway) -> Health {
        Health {
            pathway,
            active: false,
            causes: Faults::NONE,
            last_bad: f64::NEG_INFINITY,
        }
    }

    /// Updates with the faults detected at time `t` (information flags ignored); returns
    /// whether the pathway may be used now. Logs transitions.
    pub fn update(
        &mut self,
        t: f64,
        detected: Faults,
        log: &mut FaultLog,
        recovery_time: f64,
    ) -> bool {
        let bad = detected.without(Faults::INFORMATION);
        if !bad.is_empty() {
            if self.active || !self.causes.contains(bad) {
                log.push(FaultEvent {
                    t,
                    pathway: self.pathway,
                    cause: bad,
                    raised: true,
                });
            }
            self.active = false;
            self.causes.insert(bad);
            self.last_bad = t;
        } else if !self.active
            && (t - self.last_bad >= recovery_time || self.last_bad == f64::NEG_INFINITY)
        {
            if !self.causes.is_empty() {
                log.push(FaultEvent {
                    t,
                    pathway: self.pathway,
                    cause: self.causes,
                    raised: false,
                });
            }
            self.active = true;
            self.causes = Faults::NONE;
        }
        self.active
    }

    /// True while the pathway is in use.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Causes recorded since the pathway was last healthy (empty when active).
    pub fn causes(&self) -> Faults {
        self.causes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_disables_at_once_and_recovery_waits() {
        let mut log = FaultLog::default();
        let mut h = Health::new(Pathway::Gyro);
        assert!(h.update(0.0, Faults::NONE, &mut log, 0.2));
        assert!(!h.update(0.01, Faults::GYRO_FROZEN, &mut log, 0.2));
        assert!(!h.update(0.1, Faults::NONE, &mut log, 0.2));
        // Flicker restarts the wait.
        assert!(!h.update(0.15, Faults::GYRO_SPIKE, &mut log, 0.2));
        assert!(!h.update(0.3, Faults::NONE, &mut log, 0.2));
        assert!(h.update(0.36, Faults::NONE, &mut log, 0.2));
        let events: Vec<_> = log.iter().copied().collect();
        assert_eq!(events.len(), 3);
        assert!(events[0].raised && events[0].cause == Faults::GYRO_FROZEN);
        assert!(events[1].raised && events[1].cause == Faults::GYRO_SPIKE);
        assert!(!events[2].raised && events[2].t == 0.36);
        // Information flags never disable.
        assert!(h.update(0.4, Faults::SATURATED, &mut log, 0.2));
    }
}
