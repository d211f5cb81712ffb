//! The one table style of the command line.

/// A table with the command line's style and `header`.
pub fn table(header: &[&str]) -> comfy_table::Table {
    let mut t = comfy_table::Table::new();
    t.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
    t.set_header(header.iter().copied());
    t
}

/// The process's peak resident memory so far, as a cell.
pub fn peak_rss() -> String {
    wasn::workload::bench::peak_rss_mib().map_or_else(|| "-".into(), |m| format!("{m:.0}"))
}
