//! Human-readable transcripts of session responses (`wasn replay`,
//! `wasn recommend`). Formatting only.

use std::io::Write;
use wasn::engine::{Acquisition, Explanation};
use wasn::session::Response;
use wasn::vocab::short;

/// Writes one response: the request that caused it, the recommendation and
/// its explanation.
///
/// # Errors
/// On IO errors.
pub fn write_response(
    out: &mut dyn Write,
    request: Option<(&str, &str)>,
    r: &Response,
) -> std::io::Result<()> {
    if let Some((place, line)) = request {
        writeln!(out, "\n> {line}    ({place})")?;
    }
    if let Some(notice) = &r.notice {
        writeln!(out, "  notice: {notice}")?;
    }
    if let Some(e) = &r.error {
        writeln!(out, "  error: {e}")?;
        return Ok(());
    }
    if let Some(step) = &r.step {
        match &step.recommendation {
            Some(rec) => writeln!(
                out,
                "  {}: {}({}){}",
                r.status,
                short(rec.action.as_str()),
                short(rec.target.as_str()),
                if rec.epistemic { "  [epistemic]" } else { "" }
            )?,
            None => writeln!(out, "  {}", r.status)?,
        }
        write_explanation(out, &step.explanation)?;
    }
    if let Some(a) = &r.acquisition {
        write_acquisition(out, r, a)?;
    }
    Ok(())
}

/// The reason, the grounding, both winner-take-alls, dummies and the BoP.
fn write_explanation(out: &mut dyn Write, x: &Explanation) -> std::io::Result<()> {
    writeln!(out, "    why: {}", shorten_all(&x.reason))?;
    for g in &x.grounding {
        let what = match (&g.matched, g.via) {
            (Some(m), via) => format!("matched {} via {via} (SIM {:.2})", short(m.as_str()), g.sim),
            (None, via) => via.to_string(),
        };
        writeln!(out, "    input {}: {what}", shorten_all(&g.input))?;
    }
    for (label, scores) in [
        ("COS activation", &x.top_activations),
        ("action activation", &x.action_activations),
    ] {
        if !scores.is_empty() {
            let top: Vec<String> = scores
                .iter()
                .map(|s| format!("{} {:.3}", short(s.node.as_str()), s.activation))
                .collect();
            writeln!(out, "    {label}: {}", top.join(", "))?;
        }
    }
    for d in &x.dummies {
        writeln!(
            out,
            "    dummy {} for {} (winner {}): {}",
            short(d.iri.as_str()),
            shorten_all(&d.input),
            d.winner
                .as_ref()
                .map_or_else(|| "none".into(), |w| short(w.as_str())),
            d.status
        )?;
    }
    let subgoals: Vec<String> = x.subgoals.iter().map(|s| short(s.as_str())).collect();
    writeln!(
        out,
        "    BoP: {} nodes; subgoals: {}",
        x.bop_size,
        subgoals.join(", ")
    )
}

/// The outcome and what eq. (12) and the merges changed.
fn write_acquisition(out: &mut dyn Write, r: &Response, a: &Acquisition) -> std::io::Result<()> {
    writeln!(
        out,
        "  {}: outcome {} — {} weight(s) updated by eq. (12), {} relation(s) inferred",
        r.status,
        if a.success { "success" } else { "failure" },
        a.changes.len(),
        a.inferred.len()
    )?;
    for c in &a.changes {
        writeln!(
            out,
            "    {}: {:.3} → {:.3}",
            shorten_all(&c.edge),
            c.before,
            c.after
        )?;
    }
    for i in &a.inferred {
        writeln!(out, "    inferred {}", shorten_all(i))?;
    }
    Ok(())
}

/// Shortens every `<iri>` inside a sentence.
fn shorten_all(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        let Some(end) = rest[start..].find('>') else {
            break;
        };
        out.push_str(&rest[..start]);
        out.push_str(&short(&rest[start + 1..start + end]));
        rest = &rest[start + end + 1..];
    }
    out.push_str(rest);
    let words: Vec<String> = out
        .split(' ')
        .map(|w| {
            if w.contains("://") {
                short(w)
            } else {
                w.to_owned()
            }
        })
        .collect();
    words.join(" ")
}
