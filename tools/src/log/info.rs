//! `irfront-log info`: bursts, frames, drops, faults and the time span of a flight.

use std::fmt::Write as _;

use super::read::LogFacts;
use super::records::Summary;

fn counter(facts: &LogFacts, name: &str) -> Option<u64> {
    facts.diagnostics.as_ref()?.get(name)?.as_u64()
}

/// The report `info` prints.
pub fn report(facts: &LogFacts, bursts: &[Summary]) -> String {
    let mut s = String::new();
    for f in &facts.files {
        let _ = write!(s, "file {}: {} messages", f.path.display(), f.messages);
        match &f.cut {
            Some(why) => {
                let _ = writeln!(
                    s,
                    ", CUT SHORT ({why}); `irfront-log recover` makes a clean copy"
                );
            }
            None => s.push('\n'),
        }
    }
    match facts.span_ns {
        Some((a, b)) => {
            let _ = writeln!(
                s,
                "time span: {:.3} .. {:.3} s ({:.1} s)",
                a as f64 * 1e-9,
                b as f64 * 1e-9,
                (b - a) as f64 * 1e-9
            );
        }
        None => s.push_str("time span: no messages\n"),
    }
    let _ = writeln!(
        s,
        "frames: {} processed, {} with a front",
        facts.frames, facts.frames_with_front
    );
    if facts.diagnostics.is_some() {
        let c = |n| counter(facts, n).unwrap_or(0);
        let _ = writeln!(
            s,
            "drops: {} dropped (ring full), {} corrupt, {} pipeline errors, {} camera outages, {} sink errors, {} link errors",
            c("dropped"),
            c("corrupt"),
            c("pipeline_errors"),
            c("source_lost"),
            c("sink_errors"),
            c("link_errors")
        );
    } else {
        s.push_str("drops: no diagnostics in the log\n");
    }
    let _ = writeln!(s, "faults: {}", facts.faults.len());
    for (level, text) in facts.faults.iter().take(20) {
        let l = if *level >= 4 { "error" } else { "warning" };
        let _ = writeln!(s, "  {l}: {text}");
    }
    if facts.faults.len() > 20 {
        let _ = writeln!(s, "  … {} more", facts.faults.len() - 20);
    }
    let _ = writeln!(s, "bursts: {}", bursts.len());
    for b in bursts {
        let _ = writeln!(
            s,
            "  burst {:>4}: x/c {:.4} ± {:.4}  frames {}/{}  t {:.2}..{:.2} s  CNR {:.1}  wedges {}  span lost {:.2}",
            b.burst,
            b.dominant_xc,
            b.uncertainty_xc,
            b.n_used,
            b.n_frames,
            b.t_start_s,
            b.t_end_s,
            b.cnr,
            b.wedges,
            b.span_lost
        );
    }
    s
}
