//! One step's BoP as Graphviz DOT, for people's own tools: the same
//! classes, marks and weights as the SVG, as DOT attributes.
//!
//! Architecture invariant: every identifier and label is a quoted DOT
//! string with `"` and `\` escaped, so no IRI or label can break the file.

use super::board::{Board, BoardNode, Kind};
use super::svg::colour;
use std::fmt::Write;

/// `text` as a quoted DOT string.
#[must_use]
pub fn quote(text: &str) -> String {
    let mut q = String::with_capacity(text.len() + 2);
    q.push('"');
    for c in text.chars() {
        match c {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            '\n' => q.push_str("\\n"),
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

fn shape(kind: Kind) -> &'static str {
    match kind {
        Kind::Place => "ellipse",
        Kind::Input => "diamond",
        Kind::Action | Kind::Context => "hexagon",
        _ => "box",
    }
}

fn node_line(out: &mut String, node: &BoardNode) {
    let mut style = vec!["filled"];
    if node.kind == Kind::Dummy || node.subgoal {
        style.push("dashed");
    }
    if node.kind == Kind::Object {
        style.push("rounded");
    }
    // Activation as the fill's alpha (eq. 9 output, 0–1).
    let alpha = (20.0 + 215.0 * node.activation.clamp(0.0, 1.0)) as u8;
    let fill = if node.removed {
        "#a0aec0".to_owned()
    } else {
        format!("{}{alpha:02x}", colour(node.kind))
    };
    let outline = if node.winner {
        "#d69e2e"
    } else {
        colour(node.kind)
    };
    let width = if node.winner {
        4
    } else if node.new {
        3
    } else {
        1
    };
    let tooltip = format!(
        "{}: activation {:.3}{}",
        node.kind.name(),
        node.activation,
        node.score
            .map(|s| format!(", link score {s:.3}"))
            .unwrap_or_default()
    );
    let _ = writeln!(
        out,
        "  {} [label={}, class={}, shape={}, style={}, fillcolor={}, color={}, penwidth={}, tooltip={}];",
        quote(&node.key),
        quote(&node.label),
        quote(node.kind.name()),
        shape(node.kind),
        quote(&style.join(",")),
        quote(&fill),
        quote(outline),
        width,
        quote(&tooltip),
    );
}

/// The DOT of `board`.
#[must_use]
pub fn draw(board: &Board) -> String {
    let mut out = String::from("digraph bop {\n  node [fontname=\"sans-serif\"];\n");
    for node in &board.nodes {
        node_line(&mut out, node);
    }
    for e in &board.edges {
        let label = match e.change {
            Some((b, a)) => format!("{} {b:.2}→{a:.2}", e.label),
            None => format!("{} {:.2}", e.label, e.weight),
        };
        let style = if e.removed { "dotted" } else { "solid" };
        let _ = writeln!(
            out,
            "  {} -> {} [label={}, penwidth={:.1}, style={}];",
            quote(&e.from),
            quote(&e.to),
            quote(&label),
            0.8 + 4.0 * e.weight,
            style
        );
    }
    out.push_str("}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::quote;

    #[test]
    fn a_quoted_string_cannot_end_early() {
        assert_eq!(quote("a"), "\"a\"");
        assert_eq!(quote("say \"hi\""), "\"say \\\"hi\\\"\"");
        assert_eq!(quote("back\\slash\nline"), "\"back\\\\slash\\nline\"");
    }
}
