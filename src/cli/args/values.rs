//! The values flags take: enums with their library counterparts, and the
//! parsers of names.

use clap::ValueEnum;

/// Weight merges at load: the flag's face of `wasn::store::Merge`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MergeArg {
    /// A second reifier beside the stored one.
    Add,
    /// The larger weight.
    Max,
    /// The mean of the two.
    Mean,
    /// The loaded weight.
    Replace,
}

impl From<MergeArg> for wasn::store::Merge {
    fn from(m: MergeArg) -> Self {
        match m {
            MergeArg::Add => Self::Add,
            MergeArg::Max => Self::Max,
            MergeArg::Mean => Self::Mean,
            MergeArg::Replace => Self::Replace,
        }
    }
}

/// Query result formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ResultFormat {
    /// An aligned table.
    Table,
    /// SPARQL 1.1 Query Results JSON.
    Json,
    /// SPARQL 1.1 Query Results CSV.
    Csv,
    /// SPARQL 1.1 Query Results TSV.
    Tsv,
    /// SPARQL Query Results XML.
    Xml,
}

/// An agent of `wasn bench tasks --agents`, by its table name.
pub(super) fn agent_name(s: &str) -> Result<wasn::workload::agents::AgentKind, String> {
    use wasn::workload::agents::AgentKind;
    AgentKind::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = AgentKind::ALL.iter().map(|k| k.name()).collect();
        format!("unknown agent {s:?} (one of {})", names.join(", "))
    })
}

/// A perception of `wasn bench tasks --perception`.
pub(super) fn perception_name(s: &str) -> Result<wasn::workload::detector::Perception, String> {
    use wasn::workload::detector::Perception;
    match s {
        "identity" => Ok(Perception::Identity),
        "detections" => Ok(Perception::Detections),
        _ => Err(format!("unknown perception {s:?} (identity or detections)")),
    }
}

// --- `wasn explain` ---
/// What `wasn explain` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExplainFormat {
    /// step-NNN.svg and index.html.
    Svg,
    /// step-NNN.dot.
    Dot,
}

impl From<ExplainFormat> for wasn::explain::Format {
    fn from(f: ExplainFormat) -> Self {
        match f {
            ExplainFormat::Svg => Self::Svg,
            ExplainFormat::Dot => Self::Dot,
        }
    }
}
