//! Suggestions for SPARQL text the parser refused: the likely fix, where it
//! is cheap to tell — update text given as a query (and the converse), a
//! prefix used but never declared, a misspelt keyword at the start.
//!
//! The scan is lexical and only runs after the parser has refused the text,
//! so a wrong guess costs a useless hint, never a refused query. This module
//! does no IO and no parsing beyond the tokens it looks at.

use super::queries::PREFIXES;

/// What the text was given as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Expected {
    /// `wasn query`.
    Query,
    /// `wasn update`.
    Update,
}

const QUERY_FORMS: [&str; 4] = ["SELECT", "CONSTRUCT", "ASK", "DESCRIBE"];
const UPDATE_FORMS: [&str; 10] = [
    "INSERT", "DELETE", "CLEAR", "LOAD", "DROP", "CREATE", "ADD", "MOVE", "COPY", "WITH",
];

/// The likely fix for `text`, which the parser refused as `expected`.
pub(crate) fn hint(text: &str, expected: Expected) -> Option<String> {
    if skip_blank(text).is_empty() {
        return Some("the text is empty (or only comments)".to_owned());
    }
    let (declared, first) = prologue(text);
    let first_upper = first.map(str::to_ascii_uppercase);
    if let Some(word) = first_upper.as_deref() {
        match expected {
            Expected::Query if UPDATE_FORMS.contains(&word) => {
                return Some("this is an update; use `wasn update`".to_owned());
            }
            Expected::Update if QUERY_FORMS.contains(&word) => {
                return Some("this is a query; use `wasn query`".to_owned());
            }
            _ => {}
        }
    }
    if let Some(prefix) = undeclared_prefix(text, &declared) {
        return Some(format!(
            "prefix `{prefix}:` is not declared; add PREFIX {prefix}: <…>"
        ));
    }
    let word = first_upper?;
    let forms: &[&str] = match expected {
        Expected::Query => &QUERY_FORMS,
        Expected::Update => &UPDATE_FORMS,
    };
    if QUERY_FORMS.contains(&word.as_str()) || UPDATE_FORMS.contains(&word.as_str()) {
        return None;
    }
    forms
        .iter()
        .map(|form| (edit_distance(&word, form), form))
        .filter(|(d, _)| *d <= 2)
        .min()
        .map(|(_, form)| format!("did you mean {form}?"))
}

/// The prefixes the text declares, and its first word after the prologue
/// (`PREFIX p: <…>` and `BASE <…>` declarations, comments).
fn prologue(text: &str) -> (Vec<&str>, Option<&str>) {
    let mut declared = Vec::new();
    let mut rest = skip_blank(text);
    loop {
        let word = leading_word(rest);
        if word.eq_ignore_ascii_case("PREFIX") {
            let after = skip_blank(&rest[word.len()..]);
            let name = leading_word(after);
            declared.push(name);
            rest = skip_iri(skip_blank(after[name.len()..].trim_start_matches(':')));
        } else if word.eq_ignore_ascii_case("BASE") {
            rest = skip_iri(skip_blank(&rest[word.len()..]));
        } else {
            return (declared, (!word.is_empty()).then_some(word));
        }
        rest = skip_blank(rest);
    }
}

fn leading_word(text: &str) -> &str {
    let end = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == '-'))
        .unwrap_or(text.len());
    &text[..end]
}

/// Skips white space and `#` comments.
fn skip_blank(mut text: &str) -> &str {
    loop {
        text = text.trim_start();
        match text.strip_prefix('#') {
            Some(comment) => text = comment.find('\n').map_or("", |n| &comment[n..]),
            None => return text,
        }
    }
}

fn skip_iri(text: &str) -> &str {
    match text.strip_prefix('<') {
        Some(iri) => iri.find('>').map_or("", |n| &iri[n + 1..]),
        None => text,
    }
}

/// The first `p:` of a prefixed name outside IRIs, strings and comments
/// whose prefix is neither declared in the text nor predeclared.
fn undeclared_prefix<'a>(text: &'a str, declared: &[&str]) -> Option<&'a str> {
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'#' => i = text[i..].find('\n').map_or(bytes.len(), |n| i + n),
            b'"' | b'\'' => {
                let quote = bytes[i];
                i += 1;
                while i < bytes.len() && bytes[i] != quote {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
            }
            // An IRI has no white space; a `<` followed by some is an
            // operator.
            b'<' => match text[i + 1..].find(|c: char| c == '>' || c.is_whitespace()) {
                Some(n) if bytes[i + 1 + n] == b'>' => i += n + 2,
                _ => i += 1,
            },
            b'?' | b'$' | b'@' | b'_' => {
                i += 1 + leading_word(&text[i + 1..]).len();
            }
            c if c.is_ascii_alphabetic() => {
                let word = leading_word(&text[i..]);
                let end = i + word.len();
                // `http://`: an IRI's scheme (a `<…>` with a space, read
                // as an operator above), never a prefixed name.
                let scheme = text[end..].starts_with("://");
                if bytes.get(end) == Some(&b':')
                    && !scheme
                    && !declared.contains(&word)
                    && !PREFIXES.iter().any(|(p, _)| *p == word)
                {
                    return Some(word);
                }
                i = end + 1;
            }
            _ => i += 1,
        }
    }
    None
}

/// Levenshtein distance of two short ASCII words.
fn edit_distance(a: &str, b: &str) -> usize {
    let b = b.as_bytes();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.bytes().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (above + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != *cb));
            diagonal = above;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(text: &str, expected: Expected, hint_: Option<&str>) {
        assert_eq!(hint(text, expected).as_deref(), hint_, "{text}");
    }

    #[test]
    fn an_empty_text_and_a_broken_iri_get_no_prefix_hint() {
        check(
            "  # nothing\n",
            Expected::Query,
            Some("the text is empty (or only comments)"),
        );
        check(
            "SELECT * WHERE { <http://e/a b> ?p ?o }",
            Expected::Query,
            None,
        );
    }

    #[test]
    fn hints() {
        use Expected::{Query, Update};
        let update = Some("this is an update; use `wasn update`");
        check("INSERT DATA { <a> <b> <c> }", Query, update);
        check(
            "# c\nPREFIX ex: <http://e/>\n delete where { ?s ?p ?o }",
            Query,
            update,
        );
        check(
            "SELECT * { ?s ?p ?o }",
            Update,
            Some("this is a query; use `wasn query`"),
        );
        let nope = Some("prefix `nope:` is not declared; add PREFIX nope: <…>");
        check("SELECT * WHERE { ?s nope:p ?o }", Query, nope);
        check(
            "PREFIX ex: <http://e/> SELECT * { ?s ex:p \"a:b\" . FILTER(?x <3) } nope:x",
            Query,
            nope,
        );
        check("SELECT * WHERE { ?s wasn:weight _:b }", Query, None);
        check(
            "SELEC * WHERE { ?s ?p ?o }",
            Query,
            Some("did you mean SELECT?"),
        );
        check(
            "INSER DATA { <a> <b> 1 }",
            Update,
            Some("did you mean INSERT?"),
        );
        check("FOO BAR", Query, None);
        check("", Query, Some("the text is empty (or only comments)"));
        check("PREFIX", Query, None);
        check("PREFIX ex: <unclosed", Query, None);
    }
}
