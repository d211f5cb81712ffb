//! Protégé-era RDF/XML that oxigraph's parser refuses, made acceptable
//! without changing what it says.

/// Rewrites `<!ENTITY name 'value'>` declarations of an XML document's
/// internal subset with double quotes. Both are valid XML, but oxigraph's
/// RDF/XML parser accepts only the second; Protégé-era OWL files (KnowRob's
/// among them) use the first. Values containing `"` are left alone.
#[must_use]
pub fn normalise_xml_entities(text: &str) -> std::borrow::Cow<'_, str> {
    let Some(start) = text.find("<!DOCTYPE") else {
        return text.into();
    };
    let end = text[start..].find("]>").map_or(text.len(), |e| start + e);
    let subset = &text[start..end];
    if !subset.contains("<!ENTITY") || !subset.contains('\'') {
        return text.into();
    }
    let mut out = String::with_capacity(text.len());
    out.push_str(&text[..start]);
    let mut rest = subset;
    while let Some(i) = rest.find("<!ENTITY") {
        out.push_str(&rest[..i]);
        let decl_end = rest[i..].find('>').map_or(rest.len(), |e| i + e + 1);
        let decl = &rest[i..decl_end];
        match (decl.find('\''), decl.rfind('\'')) {
            (Some(a), Some(b)) if a < b && !decl[a + 1..b].contains('"') => {
                out.push_str(&decl[..a]);
                out.push('"');
                out.push_str(&decl[a + 1..b]);
                out.push('"');
                out.push_str(&decl[b + 1..]);
            }
            _ => out.push_str(decl),
        }
        rest = &rest[decl_end..];
    }
    out.push_str(rest);
    out.push_str(&text[end..]);
    out.into()
}
