//! The named queries of `queries/`: [`Query`] names each file once, the
//! store parses every one once at open ([`Parsed`]), and the helpers here
//! run them with terms bound as parameters.
//!
//! Architecture invariant: no SPARQL text is written or assembled here.
//! Terms are bound with `substitute_variable`, and the batched form is built
//! in the algebra (`VALUES` from parsed terms), never from text.

use super::guard;
use super::limit::Deadline;
use super::{Backend, ONTOLOGY_GRAPH, Store, StoreError};
use oxigraph::model::{GraphName, NamedNode, Term, Variable};
use oxigraph::sparql::{
    PreparedSparqlQuery, QueryEvaluationError, QueryResults, QuerySolution, QuerySolutionIter,
    SparqlEvaluator, SparqlSyntaxError,
};
use std::fmt;

/// Writes the [`Query`] enum, its list and its files from one table, so a
/// query cannot be listed in one place and missing from another.
macro_rules! named_queries {
    ($($(#[doc = $doc:literal])* $variant:ident => $file:literal,)*) => {
        /// A query of `queries/`; the compiler checks every name.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Query {
            $($(#[doc = $doc])* $variant,)*
        }

        impl Query {
            /// Every query, in declaration order (`ALL[q as usize] == q`).
            pub const ALL: &'static [Self] = &[$(Self::$variant,)*];

            /// The file name in `queries/`.
            #[must_use]
            pub const fn file(self) -> &'static str {
                match self {
                    $(Self::$variant => $file,)*
                }
            }

            /// The SPARQL text, embedded at build time.
            #[must_use]
            pub const fn text(self) -> &'static str {
                match self {
                    $(Self::$variant => include_str!(concat!("../../queries/", $file)),)*
                }
            }
        }
    };
}

named_queries! {
    /// Weighted 1-hop neighbourhood of `?node`, both directions.
    Neighbours => "neighbours.rq",
    /// The edge predicates, their super-properties and own actions.
    RelationSchema => "relation_schema.rq",
    /// Every action's preconditions and the classes it is not for.
    ActionPreconditions => "action_preconditions.rq",
    /// Whether `?node` appears in any triple (ASK).
    NodeExists => "node_exists.rq",
    /// Every IRI-to-IRI triple with its weight (the whole-wASN snapshot).
    AllEdges => "all_edges.rq",
    /// The reifiers of `?s ?p ?o` and their weights.
    EdgeReifiers => "edge_reifiers.rq",
    /// The mean stored weight of predicate `?p`.
    PredicateMeanWeight => "predicate_mean_weight.rq",
    /// Individuals per class (statistics).
    StatsClasses => "stats_classes.rq",
    /// Edges and weighted edges per predicate (statistics).
    StatsPredicates => "stats_predicates.rq",
    /// Every weight annotation with the triple it weighs.
    Weights => "weights.rq",
    /// `hasAction` targets that are not actions (validation).
    ValidateHasAction => "validate_has_action.rq",
    /// Spatially related IRIs without a class (validation).
    ValidateUntyped => "validate_untyped.rq",
    /// Triples whose reifiers carry different weights (validation).
    ValidateWeightConflicts => "validate_weight_conflicts.rq",
    /// The episodes still searching, newest first.
    ActiveEpisode => "active_episode.rq",
    /// The recorded requests of `?episode`, in order.
    EpisodeEvents => "episode_events.rq",
    /// Whether `?action` is epistemic (ASK).
    ActionIsEpistemic => "action_is_epistemic.rq",
    /// Every class with all its superclasses.
    ClassHierarchy => "class_hierarchy.rq",
    /// The actions coupled with classes, with their weights.
    ClassCouplings => "class_couplings.rq",
    /// Types, own actions and features of `?node`.
    NodeInfo => "node_info.rq",
    /// The individuals asserted of `?class` (at most 65).
    IndividualsOfClass => "individuals_of_class.rq",
    /// Every episode (or `?episode`) with status, goal and times.
    Episodes => "episodes.rq",
    /// The recommendations of `?episode`, in order.
    EpisodeRecommendations => "episode_recommendations.rq",
    /// The ended episodes started before `?before`, oldest first.
    PrunableEpisodes => "prunable_episodes.rq",
    /// Every quad of the named graphs (a remote store's pattern reads).
    Quads => "quads.rq",
    /// How many quads the named graphs hold (a remote store's length).
    CountQuads => "count_quads.rq",
    /// The named graphs (a user's query on a remote store).
    Graphs => "graphs.rq",
    /// The same, read from the quads (a server whose empty `GRAPH`
    /// pattern lists nothing).
    GraphsByQuads => "graphs_by_quads.rq",
    /// Who holds a remote store's learning lock.
    LockHolders => "lock_holders.rq",
    /// The lock's count, and the records of learning writes after
    /// `?since` (the nodes each touched).
    LearningChanges => "learning_changes.rq",
    // The counterparts, for a server of RDF 1.1 reification
    // (`--store-profile reification`), of every query above that
    // reads reifiers or walks a property path a SPARQL 1.1 server may
    // answer wrongly: see [`Query::in_profile`].
    /// `neighbours.rq` over `rdf:Statement`s.
    ReificationNeighbours => "reification/neighbours.rq",
    /// `node_info.rq` over `rdf:Statement`s.
    ReificationNodeInfo => "reification/node_info.rq",
    /// `all_edges.rq` over `rdf:Statement`s.
    ReificationAllEdges => "reification/all_edges.rq",
    /// `edge_reifiers.rq` over `rdf:Statement`s.
    ReificationEdgeReifiers => "reification/edge_reifiers.rq",
    /// `predicate_mean_weight.rq` over `rdf:Statement`s.
    ReificationPredicateMeanWeight => "reification/predicate_mean_weight.rq",
    /// `stats_classes.rq` without the statements' class.
    ReificationStatsClasses => "reification/stats_classes.rq",
    /// `stats_predicates.rq` over `rdf:Statement`s.
    ReificationStatsPredicates => "reification/stats_predicates.rq",
    /// `weights.rq` over `rdf:Statement`s (the triple as `?ts ?tp ?to`).
    ReificationWeights => "reification/weights.rq",
    /// `validate_weight_conflicts.rq` over `rdf:Statement`s.
    ReificationValidateWeightConflicts => "reification/validate_weight_conflicts.rq",
    /// `class_couplings.rq` over `rdf:Statement`s.
    ReificationClassCouplings => "reification/class_couplings.rq",
    /// `validate_has_action.rq` with the class chain bounded (plain
    /// SPARQL 1.1 that Virtuoso 7 answers right).
    ReificationValidateHasAction => "reification/validate_has_action.rq",
    /// `action_is_epistemic.rq` with the class chain bounded.
    ReificationActionIsEpistemic => "reification/action_is_epistemic.rq",
    /// Whether a server has `LATERAL` (ASK).
    ProbeLateral => "probe_lateral.rq",
}

impl Query {
    /// Whether the query reads only graphs it names (`GRAPH ?episode`):
    /// on a remote store it gets no `FROM`, which would hide them.
    #[must_use]
    pub const fn names_its_graphs(self) -> bool {
        matches!(
            self,
            Self::ActiveEpisode
                | Self::EpisodeEvents
                | Self::EpisodeRecommendations
                | Self::Episodes
                | Self::PrunableEpisodes
                | Self::Quads
                | Self::CountQuads
                | Self::Graphs
                | Self::GraphsByQuads
                | Self::LockHolders
                | Self::LearningChanges
                | Self::ProbeLateral
        )
    }
}

/// How a store holds the wASN's weights: which of the named queries it
/// is asked.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum StoreProfile {
    /// RDF 1.2 reifiers and triple terms (`r rdf:reifies <<( s p o )>>`).
    #[default]
    Rdf12,
    /// RDF 1.1 reification (`r a rdf:Statement ; rdf:subject s ;
    /// rdf:predicate p ; rdf:object o`), plain SPARQL 1.1: for servers
    /// without triple terms (`store::statement`).
    Reification,
}

impl Query {
    /// This query's counterpart for a store of `profile`: itself for
    /// [`StoreProfile::Rdf12`], and for [`StoreProfile::Reification`] the
    /// file of `queries/reification/` when it reads reifiers or walks a
    /// class chain.
    #[must_use]
    pub const fn in_profile(self, profile: StoreProfile) -> Self {
        if matches!(profile, StoreProfile::Rdf12) {
            return self;
        }
        match self {
            Self::Neighbours => Self::ReificationNeighbours,
            Self::NodeInfo => Self::ReificationNodeInfo,
            Self::AllEdges => Self::ReificationAllEdges,
            Self::EdgeReifiers => Self::ReificationEdgeReifiers,
            Self::PredicateMeanWeight => Self::ReificationPredicateMeanWeight,
            Self::StatsClasses => Self::ReificationStatsClasses,
            Self::StatsPredicates => Self::ReificationStatsPredicates,
            Self::Weights => Self::ReificationWeights,
            Self::ValidateWeightConflicts => Self::ReificationValidateWeightConflicts,
            Self::ClassCouplings => Self::ReificationClassCouplings,
            Self::ValidateHasAction => Self::ReificationValidateHasAction,
            Self::ActionIsEpistemic => Self::ReificationActionIsEpistemic,
            other => other,
        }
    }
}

impl fmt::Display for Query {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.file())
    }
}

pub use crate::vocab::PREFIXES;

/// An evaluator that knows [`PREFIXES`], for the user's queries.
pub(super) fn evaluator() -> SparqlEvaluator {
    let mut e = SparqlEvaluator::new();
    for (p, iri) in PREFIXES {
        e = e.with_prefix(*p, *iri).expect("static prefixes are valid");
    }
    e
}

/// A parser that knows [`PREFIXES`], for the user's queries (parsed to
/// algebra, which [`super::guard`] can put checks in).
pub(super) fn parser() -> spargebra::SparqlParser {
    let mut p = spargebra::SparqlParser::new();
    for (prefix, iri) in PREFIXES {
        p = p
            .with_prefix(*prefix, *iri)
            .expect("static prefixes are valid");
    }
    p
}

/// Every [`Query`] parsed once: prepared for evaluation, and as algebra for
/// the batched forms. Indexed by `query as usize`.
pub(super) struct Parsed {
    prepared: Vec<PreparedSparqlQuery>,
    algebra: Vec<spargebra::Query>,
}

impl Parsed {
    /// Parses every query.
    ///
    /// # Errors
    /// When a file of `queries/` does not parse (a bug, caught by the tests).
    pub(super) fn new() -> Result<Self, SparqlSyntaxError> {
        let mut prepared = Vec::with_capacity(Query::ALL.len());
        let mut algebra = Vec::with_capacity(Query::ALL.len());
        for q in Query::ALL {
            prepared.push(SparqlEvaluator::new().parse_query(q.text())?);
            algebra.push(spargebra::SparqlParser::new().parse_query(q.text())?);
        }
        Ok(Self { prepared, algebra })
    }

    fn prepared(&self, q: Query) -> PreparedSparqlQuery {
        self.prepared[q as usize].clone()
    }

    /// The query ready for `deadline`, or as prepared at open without one.
    fn prepared_within(&self, q: Query, deadline: Option<&Deadline>) -> PreparedSparqlQuery {
        match deadline {
            Some(d) => guard::cancellable(SparqlEvaluator::new(), d)
                .for_query(self.algebra[q as usize].clone()),
            None => self.prepared(q),
        }
    }

    pub(in crate::store) fn algebra(&self, q: Query) -> spargebra::Query {
        self.algebra[q as usize].clone()
    }
}

/// The graphs a named query sees as its default graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Graphs {
    /// The knowledge base and the ontology graph: what the engine reads.
    WithOntology,
    /// The knowledge base alone: statistics, validation, and queries that
    /// name their graphs themselves (episodes).
    KnowledgeBase,
}

fn set_graphs(prepared: &mut PreparedSparqlQuery, graphs: Graphs) {
    if graphs == Graphs::WithOntology {
        prepared.dataset_mut().set_default_graph(vec![
            GraphName::DefaultGraph,
            ONTOLOGY_GRAPH.into_owned().into(),
        ]);
    }
}

impl Store {
    /// Runs a named query with `bindings` substituted.
    pub(super) fn run(
        &self,
        q: Query,
        graphs: Graphs,
        bindings: &[(&str, Term)],
    ) -> Result<QueryResults<'static>, StoreError> {
        let ox = match &self.backend {
            Backend::Remote(remote) => {
                return remote.named_query(&self.remote_named(q, graphs, bindings)?);
            }
            Backend::Embedded(ox) => ox,
        };
        let deadline = self.internal_deadline()?;
        let mut prepared = self.queries.prepared_within(q, deadline.as_ref());
        set_graphs(&mut prepared, graphs);
        let mut bound = prepared.on_store(ox);
        for (var, term) in bindings {
            bound = bound.substitute_variable(Variable::new_unchecked(*var), term.clone());
        }
        self.limited(deadline, || bound.execute())
    }

    /// The solutions of a named SELECT query, one at a time (for the full
    /// scans, which must not hold every row).
    pub(super) fn stream(
        &self,
        q: Query,
        graphs: Graphs,
        bindings: &[(&str, Term)],
    ) -> Result<QuerySolutionIter<'static>, StoreError> {
        match self.run(q, graphs, bindings)? {
            QueryResults::Solutions(s) => Ok(s),
            _ => Err(StoreError::Shape(q)),
        }
    }

    /// The solutions of a named SELECT query.
    pub(super) fn select(
        &self,
        q: Query,
        graphs: Graphs,
        bindings: &[(&str, Term)],
    ) -> Result<Vec<QuerySolution>, StoreError> {
        self.stream(q, graphs, bindings)?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| self.internal_cancelled(e))
    }

    /// The answer of a named ASK query.
    pub(super) fn ask(&self, q: Query, bindings: &[(&str, Term)]) -> Result<bool, StoreError> {
        match self.run(q, Graphs::WithOntology, bindings)? {
            QueryResults::Boolean(b) => Ok(b),
            _ => Err(StoreError::Shape(q)),
        }
    }

    /// Runs a named query once for many values of `variable`: the query's
    /// pattern is evaluated per value, as `VALUES ?variable { … } LATERAL
    /// { pattern }` built in oxigraph's algebra from the parsed terms.
    pub(super) fn select_batch(
        &self,
        q: Query,
        variable: &str,
        values: &[NamedNode],
    ) -> Result<Vec<QuerySolution>, StoreError> {
        use spargebra::algebra::GraphPattern;
        let ox = match &self.backend {
            Backend::Remote(remote) => return self.remote_batch(remote, q, variable, values),
            Backend::Embedded(ox) => ox,
        };
        let spargebra::Query::Select {
            dataset,
            pattern,
            base_iri,
        } = self.queries.algebra(q)
        else {
            return Err(StoreError::Shape(q));
        };
        let values = GraphPattern::Values {
            variables: vec![Variable::new_unchecked(variable)],
            bindings: values
                .iter()
                .map(|v| vec![Some(spargebra::term::GroundTerm::NamedNode(v.clone()))])
                .collect(),
        };
        let lateral = |inner: GraphPattern| GraphPattern::Lateral {
            left: Box::new(values.clone()),
            right: Box::new(inner),
        };
        let pattern = match pattern {
            GraphPattern::Project { inner, variables } => GraphPattern::Project {
                inner: Box::new(lateral(*inner)),
                variables,
            },
            other => lateral(other),
        };
        let query = spargebra::Query::Select {
            dataset,
            pattern,
            base_iri,
        };
        let deadline = self.internal_deadline()?;
        let mut prepared = match &deadline {
            Some(d) => guard::cancellable(SparqlEvaluator::new(), d).for_query(query),
            None => SparqlEvaluator::new().for_query(query),
        };
        set_graphs(&mut prepared, Graphs::WithOntology);
        let bound = prepared.on_store(ox);
        match self.limited(deadline, || bound.execute())? {
            QueryResults::Solutions(s) => Ok(s
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| self.internal_cancelled(e))?),
            _ => Err(StoreError::Shape(q)),
        }
    }

    /// Runs a named query's evaluation, stopped by the store's query limit
    /// when `limited`.
    fn limited(
        &self,
        deadline: Option<Deadline>,
        execute: impl FnOnce() -> Result<QueryResults<'static>, QueryEvaluationError>,
    ) -> Result<QueryResults<'static>, StoreError> {
        let Some(deadline) = deadline else {
            return Ok(execute()?);
        };
        execute()
            .map(|r| guard::owning(r, deadline))
            .map_err(|e| self.internal_cancelled(e))
    }

    /// A named query's error: the limit's when oxigraph says cancelled.
    pub(super) fn internal_cancelled(&self, e: QueryEvaluationError) -> StoreError {
        match (e, self.query_limit()) {
            (QueryEvaluationError::Cancelled, Some(limit)) => StoreError::QueryCancelled {
                seconds: limit.as_secs_f64(),
            },
            (e, _) => e.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn every_query_parses_both_ways() -> Result<(), SparqlSyntaxError> {
        let parsed = Parsed::new()?;
        assert_eq!(parsed.prepared.len(), Query::ALL.len());
        assert_eq!(parsed.algebra.len(), Query::ALL.len());
        Ok(())
    }

    #[test]
    fn the_list_is_indexed_by_discriminant_and_files_are_distinct() {
        let mut files = HashSet::new();
        for (i, q) in Query::ALL.iter().enumerate() {
            assert_eq!(*q as usize, i, "{q}");
            assert!(files.insert(q.file()), "{q} is listed twice");
            assert!(q.text().starts_with('#'), "{q} has a header comment");
        }
    }

    #[test]
    fn the_reification_profile_asks_plain_sparql_1_1_of_rdf_1_1_data() {
        let learn = include_str!("../../queries/reification/learn.ru");
        let mut counterparts = 0;
        for q in Query::ALL {
            let other = q.in_profile(StoreProfile::Reification);
            assert_eq!(q.in_profile(StoreProfile::Rdf12), *q);
            if other == *q {
                assert!(!q.text().contains("{|"), "{q} reads reifiers");
                assert!(!q.text().contains("reifies"), "{q} reads reifiers");
                continue;
            }
            counterparts += 1;
            assert!(other.file().starts_with("reification/"), "{other}");
            assert_eq!(other.in_profile(StoreProfile::Reification), other);
            for text in [other.text(), learn] {
                let body: String = text.lines().filter(|l| !l.starts_with('#')).collect();
                for not_1_1 in ["<<", "{|", "LATERAL", "reifies", "isTRIPLE"] {
                    assert!(!body.contains(not_1_1), "{other} uses {not_1_1}");
                }
                assert!(!body.contains("subClassOf*"), "{other} walks a path");
            }
        }
        assert_eq!(counterparts, 12);
    }

    #[test]
    fn a_batched_query_is_a_select() -> Result<(), SparqlSyntaxError> {
        let parsed = Parsed::new()?;
        for q in [Query::Neighbours, Query::NodeInfo] {
            assert!(
                matches!(parsed.algebra(q), spargebra::Query::Select { .. }),
                "{q}"
            );
        }
        Ok(())
    }
}
