//! The paper's claims (SPEC §7), each checked against our numbers. The verdict is computed
//! from the indices; nothing is assumed.

use crate::control::Method;
use crate::paper::PaperResults;

/// Two indices count as "about equal" when within this relative margin.
pub const SIMILAR: f64 = 0.25;

/// One claim and what our runs say about it.
#[derive(Debug, Clone)]
pub struct Claim {
    /// The claim, as the paper makes it.
    pub text: String,
    /// True when our numbers bear it out.
    pub holds: bool,
    /// The numbers behind the verdict.
    pub evidence: String,
}

fn similar(a: f64, b: f64) -> bool {
    (a - b).abs() <= SIMILAR * a.abs().max(b.abs())
}

/// RMS of a series.
pub fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x * x;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// The best individual mechanism (IK, VOR or OKR) in `scenario`: its index and which it is
/// (the first of them on a tie).
pub fn best_individual(r: &PaperResults, scenario: &str) -> (f64, Method) {
    [Method::Ik, Method::Vor, Method::Okr]
        .into_iter()
        .map(|m| (r.index(scenario, m), m))
        .fold(
            (f64::INFINITY, Method::Ik),
            |a, b| if b.0 < a.0 { b } else { a },
        )
}

/// Evaluates every claim of SPEC §7.
pub fn evaluate(r: &PaperResults) -> Vec<Claim> {
    use Method::*;
    let i = |s: &str, m: Method| r.index(s, m);
    let f = |v: f64| format!("{v:.3}");
    let mut out = Vec::new();
    let mut claim = |text: &str, holds: bool, evidence: String| {
        out.push(Claim {
            text: text.to_string(),
            holds,
            evidence,
        });
    };
    let (sr, er, et) = ("self-robot", "external-robot", "external-target");

    let (n, ik, vor, okr) = (i(sr, None), i(sr, Ik), i(sr, Vor), i(sr, Okr));
    claim(
        "Self Robot: IK best, then VOR, then OKR; all better than None.",
        ik < vor && vor < okr && okr < n,
        format!(
            "IK {} < VOR {} < OKR {} < None {}",
            f(ik),
            f(vor),
            f(okr),
            f(n)
        ),
    );
    let (n, ik, vor, okr) = (i(er, None), i(er, Ik), i(er, Vor), i(er, Okr));
    claim(
        "External Robot: IK ≈ None (it cannot see the perturbation); VOR best; OKR helps.",
        similar(ik, n) && vor < ik.min(okr) && okr < n,
        format!(
            "IK {} vs None {}; VOR {}; OKR {}",
            f(ik),
            f(n),
            f(vor),
            f(okr)
        ),
    );
    let (n, ik, vor, okr) = (i(et, None), i(et, Ik), i(et, Vor), i(et, Okr));
    claim(
        "External Target: only OKR helps.",
        okr < n && similar(ik, n) && similar(vor, n) && okr < ik.min(vor),
        format!(
            "OKR {} vs None {}; IK {}; VOR {}",
            f(okr),
            f(n),
            f(ik),
            f(vor)
        ),
    );
    for s in [sr, er, et] {
        let best = best_individual(r, s);
        let reaf = i(s, Reafference);
        claim(
            &format!(
                "{s}: Reafference ≈ the best individual mechanism (within {:.0}%), with no tuning.",
                SIMILAR * 100.0
            ),
            reaf <= best.0 * (1.0 + SIMILAR),
            format!(
                "Reafference {} vs best individual {} ({})",
                f(reaf),
                f(best.0),
                best.1.as_str()
            ),
        );
    }
    for s in [sr, er] {
        let (sum, reaf) = (i(s, Sum), i(s, Reafference));
        let best = best_individual(r, s).0;
        claim(
            &format!("{s}: Sum over-compensates (worse than the best individual mechanism and than Reafference)."),
            sum > best && sum > reaf,
            format!("Sum {} vs best individual {} and Reafference {}", f(sum), f(best), f(reaf)),
        );
    }
    for s in [sr, er, et] {
        let mean = i(s, Mean);
        let best = best_individual(r, s).0;
        claim(
            &format!("{s}: Mean under-compensates (worse than the best individual mechanism)."),
            mean > best,
            format!("Mean {} vs best individual {}", f(mean), f(best)),
        );
    }
    if let Some(run) = r.run(sr, Reafference) {
        let skip = |t: f64| t > 1.0;
        let g_af = rms(run
            .ticks
            .iter()
            .filter(|t| skip(t.t))
            .map(|t| t.gyro.afference.z));
        let g_ex = rms(run
            .ticks
            .iter()
            .filter(|t| skip(t.t))
            .map(|t| t.gyro.exafference.z));
        let s_af = rms(run
            .ticks
            .iter()
            .filter(|t| skip(t.t))
            .map(|t| t.slip.afference.u));
        let s_ex = rms(run
            .ticks
            .iter()
            .filter(|t| skip(t.t))
            .map(|t| t.slip.exafference.u));
        claim(
            "Fig. 7–8: in Self Robot the reafference tracks the afference and the exafference stays near zero (RMS below 20% of the afference's), for the gyro and for the slip.",
            g_ex < 0.2 * g_af && s_ex < 0.2 * s_af,
            format!(
                "gyro yaw RMS: afference {:.4} rad/s, exafference {:.4} rad/s; horizontal slip RMS: afference {:.4} rad/s, exafference {:.4} rad/s",
                g_af, g_ex, s_af, s_ex
            ),
        );
    }
    out
}
