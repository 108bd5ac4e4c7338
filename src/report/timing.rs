//! Where the time of a batch of runs went: rendering, eq. 9's flow (with the OKR's slip read
//! from it), and everything else (simulation, control, logging), summed over the runs and per
//! frame — the figures to compare with a time budget.

use crate::paper::PaperResults;

/// The time of a batch of runs, summed over its runs (s of the threads that ran them).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatchTiming {
    /// Runs.
    pub runs: usize,
    /// Frame pairs measured (eq. 9) over all runs.
    pub frames: usize,
    /// Wall time of the whole batch (s).
    pub batch_wall_s: f64,
    /// Sum of the runs' own wall times (s): the thread time, about the CPU time when every run
    /// has a core to itself.
    pub thread_s: f64,
    /// Of which rendering (s).
    pub render_s: f64,
    /// Of which eq. 9's flow and the slip (s).
    pub flow_s: f64,
}

impl BatchTiming {
    /// The batch's figures from its runs' [`crate::experiment::RunTiming`].
    pub fn of(r: &PaperResults) -> BatchTiming {
        let mut t = BatchTiming {
            runs: r.runs.len(),
            batch_wall_s: r.wall_s,
            ..BatchTiming::default()
        };
        for run in &r.runs {
            t.frames += run.summary.frames;
            t.thread_s += run.timing.wall_s;
            t.render_s += run.timing.stages.render_s;
            t.flow_s += run.timing.stages.flow_s;
        }
        t
    }

    /// Thread time outside the camera's stages (s).
    pub fn other_s(&self) -> f64 {
        (self.thread_s - self.render_s - self.flow_s).max(0.0)
    }

    /// `s` per measured frame, in ms (0 without frames).
    pub fn per_frame_ms(&self, s: f64) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            1e3 * s / self.frames as f64
        }
    }

    /// The figures as JSON (`results.json`'s `timing`), `other_s` included.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "runs": self.runs,
            "frames": self.frames,
            "batch_wall_s": self.batch_wall_s,
            "thread_s": self.thread_s,
            "render_s": self.render_s,
            "flow_s": self.flow_s,
            "other_s": self.other_s(),
        })
    }

    /// One line: batch wall time, thread time and its split, per frame.
    pub fn line(&self) -> String {
        format!(
            "{} runs in {:.1} s of wall time; {:.1} s of thread time over {} frames = {:.2} ms a frame (render {:.2}, flow {:.2}, other {:.2})",
            self.runs,
            self.batch_wall_s,
            self.thread_s,
            self.frames,
            self.per_frame_ms(self.thread_s),
            self.per_frame_ms(self.render_s),
            self.per_frame_ms(self.flow_s),
            self.per_frame_ms(self.other_s()),
        )
    }

    /// The report's Markdown table.
    pub fn markdown(&self) -> String {
        let row = |name: &str, s: f64| {
            let share = if self.thread_s > 0.0 {
                100.0 * s / self.thread_s
            } else {
                0.0
            };
            format!(
                "| {name} | {s:.1} | {share:.0} % | {:.2} |\n",
                self.per_frame_ms(s)
            )
        };
        let mut md = format!(
            "{} runs, {} frame pairs measured, {:.1} s of wall time for the batch. Thread time is the sum of the runs' own wall times (about the CPU time when each run has a core to itself).\n\n| stage | thread time (s) | share | per frame (ms) |\n|---|---|---|---|\n",
            self.runs, self.frames, self.batch_wall_s
        );
        md.push_str(&row("rendering", self.render_s));
        md.push_str(&row("eq. 9's flow and the slip", self.flow_s));
        md.push_str(&row("simulation, control, logging", self.other_s()));
        md.push_str(&row("all", self.thread_s));
        md
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_and_per_frame_figures() {
        let t = BatchTiming {
            runs: 2,
            frames: 1000,
            batch_wall_s: 6.0,
            thread_s: 12.0,
            render_s: 3.0,
            flow_s: 7.0,
        };
        assert!((t.other_s() - 2.0).abs() < 1e-12);
        assert!((t.per_frame_ms(t.thread_s) - 12.0).abs() < 1e-9);
        let line = t.line();
        assert!(
            line.contains("12.00 ms a frame (render 3.00, flow 7.00, other 2.00)"),
            "{line}"
        );
        let md = t.markdown();
        assert!(md.contains("| rendering | 3.0 | 25 % | 3.00 |"), "{md}");
        assert!(md.contains("| all | 12.0 | 100 % | 12.00 |"), "{md}");
        // No frames: no division by zero.
        assert_eq!(BatchTiming::default().per_frame_ms(1.0), 0.0);
    }
}
