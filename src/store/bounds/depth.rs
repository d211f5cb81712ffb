//! Bounded nesting: a scan of Turtle-family and SPARQL text that refuses
//! input nested deeper than [`MAX_DEPTH`] before a recursive parser,
//! serializer or evaluator can overflow its stack (an abort no error
//! handling can catch, and a store no later command could read).
//!
//! The scan is lexical and streaming: brackets `( [ {`, triple terms and
//! reified triples `<< … >>` open a level; strings and comments are skipped;
//! IRIs are skipped for comments but their brackets still count, so the
//! scan may over-count (never for real data) but never under-counts.
//!
//! Architecture invariant: no IO, no allocation per byte; the state lives
//! in [`Scanner`] so a file is checked as it streams to the parser.

use std::io::Read;

/// The deepest nesting any input may have. Real knowledge bases nest a few
/// levels (a reifier's triple term, an annotation in a list); a query a few
/// tens (groups, expressions).
pub const MAX_DEPTH: usize = 128;

/// Where an input went deeper than [`MAX_DEPTH`] (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("nested deeper than {MAX_DEPTH} levels at line {line}, column {column}")]
pub struct TooDeep {
    /// Line, 1-based.
    pub line: u64,
    /// Column (in bytes), 1-based.
    pub column: u64,
}

/// Which language is scanned: SPARQL has `<` as an operator too.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Language {
    /// Turtle, TriG, N-Triples, N-Quads.
    Turtle,
    /// SPARQL queries and updates.
    Sparql,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Normal,
    /// After a `<`: an IRI, a `<<`, or (SPARQL) an operator.
    Less,
    Iri,
    Comment,
    /// `n` quote characters `q` seen at a string's start.
    Opening {
        q: u8,
        n: u8,
    },
    Short {
        q: u8,
        escaped: bool,
    },
    /// A long string, with the run of closing quotes seen so far.
    Long {
        q: u8,
        run: u8,
        escaped: bool,
    },
}

/// The scanner's state between chunks.
#[derive(Debug, Clone)]
pub struct Scanner {
    language: Language,
    state: State,
    depth: usize,
    line: u64,
    column: u64,
    greater: bool,
    /// `!`s in a row (SPARQL): the parser recurses once per `!` of
    /// `!!!…x`, so a run is as deep as that many brackets.
    bangs: usize,
}

impl Scanner {
    /// A scanner at the start of an input.
    #[must_use]
    pub fn new(language: Language) -> Self {
        Self {
            language,
            state: State::Normal,
            depth: 0,
            line: 1,
            column: 0,
            greater: false,
            bangs: 0,
        }
    }

    /// Scans the next bytes of the input.
    ///
    /// # Errors
    /// [`TooDeep`] at the first opening past [`MAX_DEPTH`].
    pub fn feed(&mut self, bytes: &[u8]) -> Result<(), TooDeep> {
        for &b in bytes {
            if b == b'\n' {
                self.line += 1;
                self.column = 0;
            } else {
                self.column += 1;
            }
            self.byte(b)?;
        }
        Ok(())
    }

    fn open(&mut self) -> Result<(), TooDeep> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(TooDeep {
                line: self.line,
                column: self.column,
            });
        }
        Ok(())
    }

    fn close(&mut self) {
        self.depth = self.depth.saturating_sub(1);
    }

    fn byte(&mut self, b: u8) -> Result<(), TooDeep> {
        match self.state {
            State::Normal => self.normal(b)?,
            State::Less => {
                self.state = State::Normal;
                match b {
                    b'<' => self.open()?,
                    // `?a < ?b`, `<=`: an operator, not an IRI.
                    b' ' | b'\t' | b'\r' | b'\n' | b'=' if self.language == Language::Sparql => {
                        self.normal(b)?;
                    }
                    _ => {
                        self.state = State::Iri;
                        self.iri(b)?;
                    }
                }
            }
            State::Iri => self.iri(b)?,
            State::Comment => {
                if b == b'\n' {
                    self.state = State::Normal;
                }
            }
            State::Opening { q, n } => {
                if b == q && n == 1 {
                    self.state = State::Opening { q, n: 2 };
                } else if b == q {
                    self.state = State::Long {
                        q,
                        run: 0,
                        escaped: false,
                    };
                } else if n == 2 {
                    // An empty string, then this byte.
                    self.state = State::Normal;
                    self.normal(b)?;
                } else {
                    self.state = State::Short { q, escaped: false };
                    self.short(q, false, b);
                }
            }
            State::Short { q, escaped } => self.short(q, escaped, b),
            State::Long { q, run, escaped } => {
                self.state = if escaped {
                    State::Long {
                        q,
                        run: 0,
                        escaped: false,
                    }
                } else if b == b'\\' {
                    State::Long {
                        q,
                        run: 0,
                        escaped: true,
                    }
                } else if b == q && run == 2 {
                    State::Normal
                } else if b == q {
                    State::Long {
                        q,
                        run: run + 1,
                        escaped: false,
                    }
                } else {
                    State::Long {
                        q,
                        run: 0,
                        escaped: false,
                    }
                };
            }
        }
        Ok(())
    }

    fn normal(&mut self, b: u8) -> Result<(), TooDeep> {
        let greater = std::mem::take(&mut self.greater);
        if self.language == Language::Sparql {
            match b {
                b'!' => {
                    self.bangs += 1;
                    if self.depth + self.bangs > MAX_DEPTH {
                        return Err(TooDeep {
                            line: self.line,
                            column: self.column,
                        });
                    }
                }
                b' ' | b'\t' | b'\r' | b'\n' => {}
                _ => self.bangs = 0,
            }
        }
        match b {
            b'(' | b'[' | b'{' => self.open()?,
            b')' | b']' | b'}' => self.close(),
            b'<' => self.state = State::Less,
            b'>' if greater => self.close(),
            b'>' => self.greater = true,
            b'#' => self.state = State::Comment,
            b'"' | b'\'' => self.state = State::Opening { q: b, n: 1 },
            _ => {}
        }
        Ok(())
    }

    fn iri(&mut self, b: u8) -> Result<(), TooDeep> {
        match b {
            b'>' => self.state = State::Normal,
            // No IRI holds a space: it was an operator after all.
            b' ' | b'\t' | b'\r' | b'\n' => self.state = State::Normal,
            // Brackets still count, so a misread `<` never hides depth.
            b'(' | b'[' | b'{' => self.open()?,
            b')' | b']' | b'}' => self.close(),
            _ => {}
        }
        Ok(())
    }

    fn short(&mut self, q: u8, escaped: bool, b: u8) {
        self.state = if escaped {
            State::Short { q, escaped: false }
        } else if b == b'\\' {
            State::Short { q, escaped: true }
        } else if b == q || b == b'\n' {
            State::Normal
        } else {
            State::Short { q, escaped: false }
        };
    }
}

/// Checks a whole text.
///
/// # Errors
/// [`TooDeep`] with the position of the first opening past the limit.
///
/// # Example
/// ```
/// use wasn::store::depth::{check, Language, MAX_DEPTH};
/// assert!(check(b"SELECT * WHERE { ?s ?p \"((((\" }", Language::Sparql).is_ok());
/// let deep = "(".repeat(MAX_DEPTH + 1);
/// assert_eq!(check(deep.as_bytes(), Language::Sparql).unwrap_err().column, MAX_DEPTH as u64 + 1);
/// ```
pub fn check(text: &[u8], language: Language) -> Result<(), TooDeep> {
    Scanner::new(language).feed(text)
}

/// A reader that scans what it passes on; too deep a nesting becomes an
/// IO error wrapping [`TooDeep`], which stops the parser reading it.
pub struct Guarded<R> {
    inner: R,
    scanner: Scanner,
}

impl<R> Guarded<R> {
    /// Guards `inner`, Turtle-family syntax.
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            scanner: Scanner::new(Language::Turtle),
        }
    }
}

impl<R: Read> Read for Guarded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.scanner
            .feed(&buf[..n])
            .map_err(std::io::Error::other)?;
        Ok(n)
    }
}

/// The [`TooDeep`] behind an IO error from a [`Guarded`] reader.
#[must_use]
pub fn too_deep(e: &std::io::Error) -> Option<TooDeep> {
    e.get_ref()?.downcast_ref::<TooDeep>().copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth_ok(text: &str, language: Language) -> bool {
        check(text.as_bytes(), language).is_ok()
    }

    /// A file of the depth fixtures, or of the bad-input corpus.
    macro_rules! fixture {
        ($path:literal) => {
            include_str!(concat!("../../../tests/fixtures/", $path))
        };
    }

    #[test]
    fn strings_comments_and_iris_do_not_count() {
        assert!(depth_ok(fixture!("depth/strings.ttl"), Language::Turtle));
    }

    #[test]
    fn triple_terms_collections_annotations_and_groups_count() {
        for (text, language) in [
            (fixture!("bad/deep_triple_term.ttl"), Language::Turtle),
            (fixture!("bad/deep_reified_triple.ttl"), Language::Turtle),
            (fixture!("bad/deep_list.ttl"), Language::Turtle),
            (fixture!("bad/deep_annotation.ttl"), Language::Turtle),
            (fixture!("bad/deep_blank_node.ttl"), Language::Turtle),
            (fixture!("bad/query_deep_groups.rq"), Language::Sparql),
            (fixture!("bad/query_deep_expression.rq"), Language::Sparql),
            (fixture!("bad/update_deep_groups.ru"), Language::Sparql),
        ] {
            assert!(!depth_ok(text, language), "{}", &text[..60.min(text.len())]);
        }
        // Shallow nesting, however long, is fine.
        let wide = "<a> <p> ( ( <b> ) ) .\n".repeat(10_000);
        assert!(depth_ok(&wide, Language::Turtle));
    }

    #[test]
    fn sparql_operators_do_not_hide_depth() {
        assert!(!depth_ok(fixture!("depth/operator.rq"), Language::Sparql));
        assert!(depth_ok(
            "SELECT * WHERE { FILTER(?a < ?b && ?c <= 2) }",
            Language::Sparql
        ));
    }

    #[test]
    fn the_position_is_of_the_first_opening_too_deep() {
        let e = check(fixture!("depth/position.ttl").as_bytes(), Language::Turtle).unwrap_err();
        assert_eq!((e.line, e.column), (2, 3 + 6 * MAX_DEPTH as u64));
    }

    #[test]
    fn a_guarded_reader_stops_the_stream() {
        let text = "(".repeat(MAX_DEPTH * 2);
        let mut out = Vec::new();
        let e = Guarded::new(text.as_bytes())
            .read_to_end(&mut out)
            .unwrap_err();
        assert_eq!(too_deep(&e).map(|t| t.line), Some(1));
    }
}
