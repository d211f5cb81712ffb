//! The user's SPARQL parsed on a thread with a large, explicit stack, and
//! the depth of its plan bounded before anything walks it on the caller's.
//!
//! Why: [`crate::store::depth`] bounds brackets, but a long *chain* nests as
//! deeply once parsed: `?a || ?a || …`, `1 + 1 + …`, `p/p/…`, `{…} UNION
//! {…} UNION …`, a run of `OPTIONAL`s or `VALUES`, a group of many triple
//! patterns (joined one by one). Each becomes a left-deep tree, and
//! oxigraph's optimiser, evaluator and destructors recurse along it: 10,000
//! links overflowed the main thread's 8 MiB stack (a debug build; an abort,
//! as deep nesting was). The parse itself runs here on [`PARSE_STACK`];
//! what comes out is at most [`MAX_PLAN_DEPTH`] levels deep, and a plan
//! that is deeper is refused and dropped on that thread.
//!
//! The depth is read off spargebra's S-expression of the algebra (one
//! parenthesis per level), with the triple patterns of a basic graph
//! pattern counted as the levels their joins become.

use crate::store::StoreError;
use crate::store::guard;
use crate::store::hint::{Expected, hint};
use crate::store::queries::parser;

/// The deepest plan a user's query or update may have: real queries have a
/// few tens of levels; a chain of a thousand `||` is better written `IN`.
pub const MAX_PLAN_DEPTH: usize = 1000;

/// The stack of the parsing thread. Only reserved: the pages a parse does
/// not touch are never committed.
const PARSE_STACK: usize = 1 << 30;

/// The longest SPARQL text taken (bulk data goes through `wasn load`).
pub const MAX_SPARQL_BYTES: usize = 4 << 20;

/// `text` parsed as a query, optimised with the deadline's checks when
/// `guarded` ([`guard::query`]).
pub(in crate::store) fn query(text: &str, guarded: bool) -> Result<spargebra::Query, StoreError> {
    query_with(text, guarded, parser)
}

/// `text` parsed as a query without the predeclared prefixes (a mapping
/// file's pose query, which declares its own).
pub(in crate::store) fn bare_query(text: &str) -> Result<spargebra::Query, StoreError> {
    query_with(text, false, spargebra::SparqlParser::new)
}

fn query_with(
    text: &str,
    guarded: bool,
    parser: fn() -> spargebra::SparqlParser,
) -> Result<spargebra::Query, StoreError> {
    on_parse_stack(text, || {
        let parsed = parser()
            .parse_query(text)
            .map_err(|e| syntax(e, text, Expected::Query))?;
        bounded(parsed.to_sse())?;
        Ok(if guarded {
            guard::query(parsed)
        } else {
            parsed
        })
    })
}

/// `text` parsed as an update, as [`query`].
pub(in crate::store) fn update(text: &str, guarded: bool) -> Result<spargebra::Update, StoreError> {
    on_parse_stack(text, || {
        let parsed = parser()
            .parse_update(text)
            .map_err(|e| syntax(e, text, Expected::Update))?;
        bounded(parsed.to_sse())?;
        Ok(if guarded {
            guard::update(parsed)
        } else {
            parsed
        })
    })
}

fn syntax(e: oxigraph::sparql::SparqlSyntaxError, text: &str, expected: Expected) -> StoreError {
    StoreError::Syntax {
        syntax: e,
        hint: hint(text, expected),
    }
}

fn bounded(sse: String) -> Result<(), StoreError> {
    let depth = sse_depth(&sse);
    if depth > MAX_PLAN_DEPTH {
        return Err(StoreError::PlanTooDeep {
            depth,
            limit: MAX_PLAN_DEPTH,
        });
    }
    Ok(())
}

/// Runs `f` on a thread with [`PARSE_STACK`]; what it returns (or its
/// panic) comes back here.
fn on_parse_stack<T: Send>(
    text: &str,
    f: impl FnOnce() -> Result<T, StoreError> + Send,
) -> Result<T, StoreError> {
    if text.len() > MAX_SPARQL_BYTES {
        return Err(StoreError::SparqlTooLong {
            length: text.len(),
            limit: MAX_SPARQL_BYTES,
        });
    }
    std::thread::scope(|scope| {
        let thread = std::thread::Builder::new()
            .name("wasn-parse".into())
            .stack_size(PARSE_STACK)
            .spawn_scoped(scope, f)
            .map_err(|source| StoreError::Io {
                path: "parse thread".to_owned(),
                source,
            })?;
        thread
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

/// The depth of an S-expression: parentheses outside strings and IRIs,
/// with each `(triple …)` of a `(bgp …)` one level more.
fn sse_depth(sse: &str) -> usize {
    let bytes = sse.as_bytes();
    // Per open parenthesis: whether it is a `(bgp`, and its triples so far.
    let mut open: Vec<(bool, usize)> = Vec::new();
    let mut max = 0;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
            }
            // `<iri>`; `(< a b)` and `(<= a b)` are operators.
            b'<' if !matches!(bytes.get(i + 1), Some(b' ' | b'=')) => {
                while i < bytes.len() && bytes[i] != b'>' {
                    i += 1;
                }
            }
            b'(' => {
                let rest = &sse[i..];
                let mut triples = 0;
                if let Some((true, count)) = open.last_mut() {
                    if rest.starts_with("(triple") || rest.starts_with("(path") {
                        *count += 1;
                        triples = *count;
                    }
                }
                open.push((rest.starts_with("(bgp"), 0));
                max = max.max(open.len() + triples.saturating_sub(1));
            }
            b')' => {
                open.pop();
            }
            _ => {}
        }
        i += 1;
    }
    max
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_depth_counts_levels_and_a_groups_triples_but_not_strings_or_iris() {
        assert_eq!(sse_depth("(a (b (c)) (d))"), 3);
        assert_eq!(sse_depth("(a \"((((\" <http://e/((>)"), 1);
        assert_eq!(
            sse_depth("(bgp (triple ?s ?p ?o) (triple ?s ?p ?o) (triple ?s ?p ?o))"),
            4
        );
        assert_eq!(
            sse_depth("(insertData (triple ?s ?p ?o) (triple ?s ?p ?o))"),
            2
        );
        assert_eq!(sse_depth("(filter (< ?a ?b) (bgp))"), 2);
    }

    #[test]
    fn a_long_chain_is_refused_and_a_long_list_is_not() {
        let chain = include_str!("../../../tests/fixtures/bad/query_chain_or.rq");
        let e = query(chain, false).err().map(|e| e.to_string());
        assert!(
            e.as_deref().is_some_and(|e| e.contains("levels deep")),
            "{e:?}"
        );
        let list = include_str!("../../../tests/fixtures/depth/long_values.rq");
        assert!(query(list, true).is_ok());
    }
}
