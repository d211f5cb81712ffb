//! IRI constants for the OMRKF ontology and the wasn vocabulary.
//!
//! `ontology/omrkf.ttl` and `ontology/wasn.ttl` are the source of truth; a
//! test (`tests/vocab.rs`) checks every constant here is declared there.

/// The OMRKF ontology text, embedded so a fresh store can be initialised.
pub const OMRKF_TTL: &str = include_str!("../ontology/omrkf.ttl");
/// The wasn vocabulary text.
pub const WASN_TTL: &str = include_str!("../ontology/wasn.ttl");
/// The bundled mapping of `wasn import-map` for KnowRob 1 (IAS) maps.
pub const KNOWROB_MAPPING_TTL: &str = include_str!("../ontology/knowrob-mapping.ttl");
/// The bundled mapping for KnowRob 2 maps in SOMA and DUL.
pub const SOMA_MAPPING_TTL: &str = include_str!("../ontology/soma-mapping.ttl");

/// The one prefix table: what user queries predeclare, what exports and
/// session requests may use, and what transcripts shorten IRIs with.
pub const PREFIXES: &[(&str, &str)] = &[
    ("rdf", "http://www.w3.org/1999/02/22-rdf-syntax-ns#"),
    ("rdfs", "http://www.w3.org/2000/01/rdf-schema#"),
    ("owl", "http://www.w3.org/2002/07/owl#"),
    ("xsd", "http://www.w3.org/2001/XMLSchema#"),
    ("omrkf", omrkf::NAMESPACE),
    ("wasn", wasn::NAMESPACE),
];

/// `name:local` for an IRI (bare or in `<…>`) under one of [`PREFIXES`];
/// the text unchanged otherwise.
///
/// # Example
/// ```
/// assert_eq!(wasn::vocab::compact("<https://w3id.org/wasn/omrkf#goto>"), "omrkf:goto");
/// assert_eq!(wasn::vocab::compact("http://example.org/a"), "http://example.org/a");
/// ```
#[must_use]
pub fn compact(iri: &str) -> String {
    let bare = iri.trim_start_matches('<').trim_end_matches('>');
    for (name, ns) in PREFIXES {
        if let Some(local) = bare.strip_prefix(ns) {
            return format!("{name}:{local}");
        }
    }
    iri.to_owned()
}

/// An IRI shortened for people: `name:local` under a known prefix, the
/// time stamp of an episode IRI, else the local name after `#` or the last
/// `/`.
///
/// # Example
/// ```
/// assert_eq!(wasn::vocab::short("http://example.org/t#thing_1"), "thing_1");
/// assert_eq!(wasn::vocab::short("https://w3id.org/wasn/omrkf#goto"), "omrkf:goto");
/// ```
#[must_use]
pub fn short(iri: &str) -> String {
    let c = compact(iri);
    if c != iri && !c.starts_with('<') {
        return c;
    }
    let bare = iri.trim_start_matches('<').trim_end_matches('>');
    if bare.starts_with("urn:wasn:episode:") {
        return bare.rsplit_once(':').map_or(bare, |(_, t)| t).to_owned();
    }
    bare.rsplit(['#', '/']).next().unwrap_or(bare).to_owned()
}

macro_rules! iris {
    ($ns:literal; $($(#[$doc:meta])* $name:ident = $local:literal;)*) => {
        /// The namespace IRI.
        pub const NAMESPACE: &str = $ns;
        $(
            $(#[$doc])*
            pub const $name: oxigraph::model::NamedNodeRef<'static> =
                oxigraph::model::NamedNodeRef::new_unchecked(concat!($ns, $local));
        )*
        /// Every constant of this module, for the declaration test.
        pub const ALL: &[oxigraph::model::NamedNodeRef<'static>] = &[$($name),*];
    };
}

/// `https://w3id.org/wasn/omrkf#`: the robot ontology.
pub mod omrkf {
    iris! { "https://w3id.org/wasn/omrkf#";
        /// Root of the knowledge classes.
        KNOWLEDGE_CLASS = "KnowledgeClass";
        /// Perception class.
        PERCEPTION = "Perception";
        /// A set of feature elements.
        FEATURE = "Feature";
        /// Context ⊔ Object ⊔ Space.
        COS = "COS";
        /// Context class.
        CONTEXT = "Context";
        /// Object class.
        OBJECT = "Object";
        /// Space class.
        SPACE = "Space";
        /// Topological node (middle-level space).
        TOPOLOGICAL_NODE = "TopologicalNode";
        /// A room (high-level space).
        ROOM = "Room";
        /// A physical object (furniture and the objects on it).
        PHYSICAL_OBJECT = "PhysicalObject";
        /// Furniture.
        FURNITURE = "Furniture";
        /// Action class.
        ACTION = "Action";
        /// Ontic actions.
        ONTIC_ACTION = "OnticAction";
        /// Epistemic actions.
        EPISTEMIC_ACTION = "EpistemicAction";
        /// A1 behaviour level.
        BEHAVIOR = "Behavior";
        /// A2 task level.
        TASK = "Task";
        /// A3 service level.
        SERVICE = "Service";
        /// goto(space).
        GOTO = "goto";
        /// turn.
        TURN = "turn";
        /// lookAround(target).
        LOOK_AROUND = "lookAround";
        /// recognizeObject(target).
        RECOGNIZE_OBJECT = "recognizeObject";
        /// localize.
        LOCALIZE = "localize";
        /// extractFeature.
        EXTRACT_FEATURE = "extractFeature";
        /// The usual goal action.
        FIND_OBJECT = "findObject";
        /// Top property of wASN edges.
        RELATED_TO = "relatedTo";
        /// Action coupling (eq. 3–4).
        HAS_ACTION = "hasAction";
        /// Model or input features of a COS node.
        HAS_FEATURE = "hasFeature";
        /// One feature element.
        ELEMENT = "element";
        /// The action a relation is coupled with.
        COUPLED_ACTION = "coupledAction";
        /// Generic spatial relation.
        SPATIAL_RELATION = "spatialRelation";
        /// on.
        ON = "on";
        /// in.
        IN = "in";
        /// left.
        LEFT = "left";
        /// right.
        RIGHT = "right";
        /// behind.
        BEHIND = "behind";
        /// inFrontOf.
        IN_FRONT_OF = "inFrontOf";
        /// near.
        NEAR = "near";
        /// connectedTo.
        CONNECTED_TO = "connectedTo";
    }
}

/// `https://w3id.org/wasn#`: weights, dummies, provenance and episodes.
pub mod wasn {
    iris! { "https://w3id.org/wasn#";
        /// Weight of a reified edge, in \[0,1\].
        WEIGHT = "weight";
        /// Dummy node class (eq. 5–6).
        DUMMY = "Dummy";
        /// Dummy → sensory input.
        DUMMY_FOR = "dummyFor";
        /// Sensory input → the class a detection named.
        DETECTED_CLASS = "detectedClass";
        /// Action → a precondition it needs.
        PRECONDITION = "precondition";
        /// Action → a class it is not for.
        NOT_FOR_CLASS = "notForClass";
        /// The class of preconditions.
        PRECONDITION_CLASS = "Precondition";
        /// The target (or what it rests on) is in view.
        TARGET_IN_VIEW = "TargetInView";
        /// The robot's place is unknown.
        PLACE_UNKNOWN = "PlaceUnknown";
        /// The target is another place.
        TARGET_ELSEWHERE = "TargetElsewhere";
        /// What the target is matters and is not known yet.
        IDENTITY_IN_QUESTION = "IdentityInQuestion";
        /// Dummy → previous winner.
        DUMMY_OF = "dummyOf";
        /// Dummy → individual it merged with.
        MERGED_WITH = "mergedWith";
        /// Status of a dummy or an episode.
        STATUS = "status";
        /// Dummy awaiting re-observation.
        PENDING = "Pending";
        /// Dummy confirmed.
        MERGED = "Merged";
        /// Dummy cleared as a false positive.
        RETRACTED = "Retracted";
        /// A weighted reifier of `x seenAt p`: where an individual was seen.
        SIGHTING = "Sighting";
        /// Sighting → the individual seen.
        SIGHTING_OF = "sightingOf";
        /// Individual (or sighting) → the place it was seen at.
        SEEN_AT = "seenAt";
        /// A weighted reifier of `C foundAt p`: where things of a class are
        /// found.
        HABIT = "Habit";
        /// Habit → the class.
        HABIT_OF = "habitOf";
        /// Class (or habit) → a place where things of the class were found.
        FOUND_AT = "foundAt";
        /// When a statement was observed or inferred.
        OBSERVED_AT = "observedAt";
        /// When a weight was last learned.
        UPDATED_AT = "updatedAt";
        /// Whether a statement was inferred.
        INFERRED = "inferred";
        /// The episode behind a statement.
        EPISODE = "episode";
        /// Episode class.
        EPISODE_CLASS = "Episode";
        /// Episode goal.
        GOAL = "goal";
        /// Episode goal action.
        GOAL_ACTION = "goalAction";
        /// BoP membership.
        IN_BOP = "inBoP";
        /// An episode's request.
        EVENT = "event";
        /// Order of an event.
        SEQUENCE = "sequence";
        /// Request JSON.
        REQUEST = "request";
        /// A recommendation.
        RECOMMENDATION = "recommendation";
        /// Recommended action.
        ACTION = "action";
        /// Recommended target.
        TARGET = "target";
        /// A dummy of an episode.
        DUMMY_NODE = "dummy";
        /// Episode outcome.
        OUTCOME = "outcome";
        /// Episode still searching.
        ACTIVE = "Active";
        /// Episode finished.
        FINISHED = "Finished";
        /// Episode ended without an outcome.
        ABANDONED = "Abandoned";
        /// Why an episode was abandoned.
        REASON = "reason";
        /// Mapping: source class → OMRKF class.
        MAPS_TO_CLASS = "mapsToClass";
        /// Mapping: source property → OMRKF relation.
        MAPS_TO_PROPERTY = "mapsToProperty";
        /// Mapping: source property → inverse OMRKF relation.
        MAPS_TO_INVERSE = "mapsToInverse";
        /// Mapping: weight of mapped relations.
        MAPPING_WEIGHT = "mappingWeight";
        /// Mapping settings.
        MAPPING = "Mapping";
        /// Mapping: pose event → object.
        POSE_OBJECT = "poseObject";
        /// Mapping: pose event → matrix.
        POSE_MATRIX = "poseMatrix";
        /// Mapping: matrix → x.
        POSE_X = "poseX";
        /// Mapping: matrix → y.
        POSE_Y = "poseY";
        /// Mapping: viewpoint connection distance.
        VIEWPOINT_DISTANCE = "viewpointDistance";
        // Map import, any ontology.
        /// Mapping: the SPARQL SELECT that reads the source's poses.
        POSE_QUERY = "poseQuery";
        /// Mapping: a source class left out on purpose.
        IGNORES_CLASS = "ignoresClass";
        // A fleet sharing one wASN.
        /// The robot that inferred a relation.
        OBSERVED_BY = "observedBy";
        /// A lock of a remote store → who holds it.
        HELD_BY = "heldBy";
        /// When a lock holder's lease ends (ms since the epoch).
        EXPIRES = "expires";
        /// A learning write's record → a node whose relations it changed.
        TOUCHED = "touched";
    }
}
