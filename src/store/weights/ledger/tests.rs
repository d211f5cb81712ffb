//! The ledger's rules over streams, spilled and not.

use super::*;
use crate::store::StoreError;
use oxigraph::model::{Literal, NamedNode};

fn n(s: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("http://example.org/t#{s}"))
}

fn reifies(r: impl Into<NamedOrBlankNode>, s: &str) -> Quad {
    let t = Triple::new(n(s), n("p"), n("o"));
    Quad::new(r, rdf::REIFIES, t, GraphName::DefaultGraph)
}

fn weight(r: impl Into<NamedOrBlankNode>, w: &str) -> Quad {
    let w = Literal::new_typed_literal(w, oxigraph::model::vocab::xsd::DECIMAL);
    Quad::new(r, wasn::WEIGHT, w, GraphName::DefaultGraph)
}

#[test]
fn renaming_keeps_a_label_within_a_file_and_changes_it_across_files() {
    let (a, b) = (Hash128::new(), Hash128::new());
    let x = BlankNode::new_unchecked("x");
    assert_eq!(a.rename(&x), a.rename(&x));
    assert_ne!(a.rename(&x), a.rename(&BlankNode::new_unchecked("y")));
    assert_ne!(a.rename(&x), b.rename(&x));
    assert!(matches!(a.rename(&x).as_str().as_bytes()[0], b'a'..=b'f'));
}

#[test]
fn blank_reifiers_are_forgotten_at_the_end_of_their_file() -> Result<(), StoreError> {
    let store = Store::in_memory()?;
    let mut ledger = Ledger::new(&store, false);
    for i in 0..100 {
        let r = BlankNode::default();
        ledger.see(&reifies(r.clone(), &format!("s{i}")), 0).ok();
        ledger.see(&weight(r, "0.5"), 0).ok();
    }
    ledger.see(&reifies(n("r"), "s"), 0).ok();
    assert_eq!(ledger.reifiers.len(), 101);
    ledger.end_file("a.ttl")?;
    assert_eq!(ledger.reifiers.len(), 1, "the named reifier stays");
    Ok(ledger.end_load(&["a.ttl".into()])?)
}

#[test]
fn each_rule_is_found_in_a_stream() -> Result<(), StoreError> {
    let store = Store::in_memory()?;
    let names = ["a.ttl".to_owned(), "b.ttl".to_owned()];
    // A weight out of range: at once, naming the triple just stated.
    let mut ledger = Ledger::new(&store, false);
    ledger.see(&reifies(n("r"), "s"), 0).ok();
    let e = ledger.see(&weight(n("r"), "1.5"), 0).unwrap_err();
    assert!(e.to_string().contains("<http://example.org/t#s>"), "{e}");
    // A second weight: at the end of the file, with every weight.
    let mut ledger = Ledger::new(&store, false);
    for q in [reifies(n("r"), "s"), weight(n("r"), "0.2")] {
        assert!(ledger.see(&q, 0).is_ok());
    }
    ledger.end_file(&names[0]).ok();
    for w in ["0.3", "0.2", "0.4"] {
        assert!(ledger.see(&weight(n("r"), w), 1).is_ok());
    }
    let e = ledger.end_file(&names[1]).unwrap_err().to_string();
    assert!(e.starts_with("b.ttl: 3 weights"), "{e}");
    // A weight on a named node reified in no file: at the end of the load.
    let mut ledger = Ledger::new(&store, false);
    assert!(ledger.see(&weight(n("q"), "0.5"), 0).is_ok());
    assert!(ledger.end_file(&names[0]).is_ok());
    assert!(ledger.end_file(&names[1]).is_ok());
    let e = ledger.end_load(&names).unwrap_err().to_string();
    assert!(
        e.starts_with("a.ttl: a weight on <http://example.org/t#q>"),
        "{e}"
    );
    Ok(())
}

#[test]
fn a_second_weight_across_spilled_runs_names_the_later_file() -> Result<(), StoreError> {
    let store = Store::in_memory()?;
    let names = ["a.ttl".to_owned(), "b.ttl".to_owned()];
    let mut ledger = Ledger::with_bound(&store, false, 4);
    for q in [reifies(n("r"), "s"), weight(n("r"), "0.2")] {
        assert!(ledger.see(&q, 0).is_ok());
    }
    // Enough reifiers to spill `r` before its second weight arrives.
    for i in 0..10 {
        let r = BlankNode::default();
        assert!(ledger.see(&reifies(r.clone(), &format!("s{i}")), 0).is_ok());
        assert!(ledger.see(&weight(r, "0.5"), 0).is_ok());
    }
    ledger.end_file(&names[0])?;
    assert!(ledger.runs.len() >= 2, "{} runs", ledger.runs.len());
    assert!(ledger.see(&weight(n("r"), "0.3"), 1).is_ok());
    // Reified in a spilled run: no error at the end of the file.
    ledger.end_file(&names[1])?;
    let e = ledger.end_load(&names).unwrap_err().to_string();
    assert!(e.starts_with("b.ttl: 2 weights (\"0.2\""), "{e}");
    assert!(e.contains("\"0.3\""), "{e}");
    Ok(())
}

#[test]
fn a_spilled_ledger_finds_what_an_unbounded_one_finds() -> Result<(), StoreError> {
    let store = Store::in_memory()?;
    let names = ["a.ttl".to_owned(), "b.ttl".to_owned()];
    // Each stream: (quads of a.ttl, quads of b.ttl).
    let streams: Vec<(Vec<Quad>, Vec<Quad>)> = vec![
        // The same weight twice, across the files: no error.
        (
            vec![reifies(n("r"), "s"), weight(n("r"), "0.4")],
            vec![weight(n("r"), "0.4")],
        ),
        // A weight first, its reifier stated in the next file.
        (vec![weight(n("q"), "0.4")], vec![reifies(n("q"), "s")]),
        // A weight on a named node no file reifies.
        (vec![weight(n("q"), "0.4")], vec![]),
        // A second, different weight in the next file.
        (
            vec![reifies(n("r"), "s"), weight(n("r"), "0.4")],
            vec![weight(n("r"), "0.9")],
        ),
    ];
    let run = |bound: usize, a: &[Quad], b: &[Quad]| -> Option<String> {
        let mut ledger = Ledger::with_bound(&store, false, bound);
        let filler = |ledger: &mut Ledger<'_>, file: usize| {
            for i in 0..8 {
                let r = BlankNode::default();
                ledger.see(&reifies(r.clone(), &format!("f{i}")), file).ok();
                ledger.see(&weight(r, "0.1"), file).ok();
            }
        };
        for (file, quads) in [a, b].into_iter().enumerate() {
            for q in quads {
                if let Err(e) = ledger.see(q, file) {
                    return Some(LoadError::rule(&names[file], e).to_string());
                }
            }
            filler(&mut ledger, file);
            if let Err(e) = ledger.end_file(&names[file]) {
                return Some(e.to_string());
            }
        }
        ledger.end_load(&names).err().map(|e| e.to_string())
    };
    for (a, b) in &streams {
        let (whole, spilled) = (run(usize::MAX, a, b), run(3, a, b));
        // The same verdict, naming the same file.
        let file = |e: &Option<String>| e.as_ref().map(|e| e[..5].to_owned());
        assert_eq!(file(&whole), file(&spilled), "{whole:?} / {spilled:?}");
    }
    assert!(
        run(3, &streams[3].0, &streams[3].1).is_some_and(|e| e.starts_with("b.ttl: 2 weights"))
    );
    Ok(())
}
