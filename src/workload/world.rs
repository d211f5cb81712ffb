//! A seeded generator of household and building knowledge bases in the
//! OMRKF ontology, for benchmarks and simulations: rooms linked by doors,
//! topological nodes, furniture, objects with spatial relations and model
//! features. The same parameters and seed give the same world, byte for byte.
//!
//! The structure follows what a home is like, not what suits the engine:
//! rooms along corridors with an occasional second door, one to three
//! navigation nodes per room, two to five pieces of furniture, zero to four
//! objects on each, neighbours on a surface related by left/right and now
//! and then one hidden behind another. Objects of one category share most of
//! their feature elements, so a partial view can be ambiguous.

use crate::vocab::{omrkf, wasn};
use oxigraph::model::vocab::{rdf, rdfs};
use oxigraph::model::{BlankNode, GraphName, Literal, NamedNode, NamedNodeRef, Quad, Term, Triple};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Generator parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WorldParams {
    /// Number of rooms.
    pub rooms: usize,
    /// Seed of the generator.
    pub seed: u64,
    /// Object categories (objects of a category look alike).
    pub categories: usize,
    /// Probability that a room gets a second door to a random earlier room.
    pub extra_door: f64,
}

impl WorldParams {
    /// A world of `rooms` rooms with the default house parameters.
    #[must_use]
    pub fn rooms(rooms: usize, seed: u64) -> Self {
        Self {
            rooms,
            seed,
            categories: 24,
            extra_door: 0.2,
        }
    }
}

/// A spatial relation between two objects on one surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Placement {
    /// `a left b`.
    Left,
    /// `a behind b` (a is hidden from the usual viewpoint).
    Behind,
}

/// An object.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Object {
    /// Index of the furniture it is on.
    pub furniture: usize,
    /// Category index.
    pub category: usize,
    /// Model feature elements.
    pub features: Vec<String>,
    /// Weight of `on` (how reliably it stays there).
    pub on_weight: f64,
    /// Relations to other objects: (placement, other object, weight).
    pub relations: Vec<(Placement, usize, f64)>,
}

/// A piece of furniture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Furniture {
    /// Its room.
    pub room: usize,
    /// The node it is seen from.
    pub node: usize,
    /// The objects on it, in left-to-right order.
    pub objects: Vec<usize>,
}

/// A topological node.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct NavNode {
    /// Its room.
    pub room: usize,
}

/// A generated world.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct World {
    /// The parameters it came from.
    pub params: WorldParams,
    /// Nodes per room.
    pub rooms: Vec<Vec<usize>>,
    /// Navigation nodes.
    pub nodes: Vec<NavNode>,
    /// Node links (doors and in-room paths): (a, b, weight).
    pub links: Vec<(usize, usize, f64)>,
    /// Furniture.
    pub furniture: Vec<Furniture>,
    /// Objects.
    pub objects: Vec<Object>,
}

/// The namespace generated individuals live in.
pub const NAMESPACE: &str = "http://example.org/world#";

impl World {
    /// Generates a world.
    #[must_use]
    pub fn generate(params: WorldParams) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let categories = params.categories.max(1);
        // Category looks: three shared elements each, drawn from a
        // vocabulary small enough that categories overlap.
        let vocabulary = (categories * 2).max(8);
        let looks: Vec<Vec<String>> = (0..categories)
            .map(|_| {
                let mut v: Vec<String> = Vec::new();
                while v.len() < 3 {
                    let e = format!("f{}", rng.random_range(0..vocabulary));
                    if !v.contains(&e) {
                        v.push(e);
                    }
                }
                v
            })
            .collect();
        let mut world = Self {
            params,
            rooms: Vec::new(),
            nodes: Vec::new(),
            links: Vec::new(),
            furniture: Vec::new(),
            objects: Vec::new(),
        };
        for room in 0..params.rooms {
            let count = rng.random_range(1..=3);
            let first = world.nodes.len();
            let ids: Vec<usize> = (first..first + count).collect();
            for _ in 0..count {
                world.nodes.push(NavNode { room });
            }
            for pair in ids.windows(2) {
                world.links.push((pair[0], pair[1], 0.9));
            }
            if room > 0 {
                // A door to a recent room: corridors make long chains with
                // side rooms, as buildings have.
                let back = rng.random_range(1..=room.min(3));
                let other = &world.rooms[room - back];
                let a = other[rng.random_range(0..other.len())];
                world.links.push((a, ids[0], 0.8));
                if room > 3 && rng.random_bool(params.extra_door) {
                    let r = rng.random_range(0..room - 1);
                    let b = world.rooms[r][0];
                    world.links.push((b, ids[count - 1], 0.7));
                }
            }
            world.rooms.push(ids.clone());
            for _ in 0..rng.random_range(2..=5) {
                world.add_furniture(room, &ids, &looks, &mut rng);
            }
        }
        world
    }

    /// One piece of furniture in `room`, near one of its nodes `ids`, with
    /// zero to four objects on it and their relations.
    fn add_furniture(
        &mut self,
        room: usize,
        ids: &[usize],
        looks: &[Vec<String>],
        rng: &mut ChaCha8Rng,
    ) {
        let categories = looks.len();
        let colours = [
            "red", "green", "blue", "white", "black", "yellow", "brown", "grey",
        ];
        let f = self.furniture.len();
        let node = ids[rng.random_range(0..ids.len())];
        self.furniture.push(Furniture {
            room,
            node,
            objects: Vec::new(),
        });
        for _ in 0..rng.random_range(0..=4) {
            let o = self.objects.len();
            let category = rng.random_range(0..categories);
            let mut features = looks[category].clone();
            features.push(colours[rng.random_range(0..colours.len())].to_owned());
            self.objects.push(Object {
                furniture: f,
                category,
                features,
                on_weight: round(rng.random_range(0.6..0.9)),
                relations: Vec::new(),
            });
            self.furniture[f].objects.push(o);
        }
        let row = self.furniture[f].objects.clone();
        for pair in row.windows(2) {
            let w = round(rng.random_range(0.5..0.8));
            self.objects[pair[0]]
                .relations
                .push((Placement::Left, pair[1], w));
        }
        if row.len() >= 2 && rng.random_bool(0.25) {
            let w = round(rng.random_range(0.4..0.7));
            self.objects[row[0]]
                .relations
                .push((Placement::Behind, row[1], w));
        }
    }

    /// The IRI of node `i`.
    #[must_use]
    pub fn node_iri(i: usize) -> String {
        format!("{NAMESPACE}node{i}")
    }

    /// The IRI of room `i`.
    #[must_use]
    pub fn room_iri(i: usize) -> String {
        format!("{NAMESPACE}room{i}")
    }

    /// The IRI of furniture `i`.
    #[must_use]
    pub fn furniture_iri(i: usize) -> String {
        format!("{NAMESPACE}furniture{i}")
    }

    /// The IRI of object `i`.
    #[must_use]
    pub fn object_iri(i: usize) -> String {
        format!("{NAMESPACE}object{i}")
    }

    /// The IRI of object category `k`: a class under
    /// `omrkf:PhysicalObject`, what a detector names.
    #[must_use]
    pub fn category_iri(k: usize) -> String {
        format!("{NAMESPACE}category{k}")
    }

    /// How many object categories the world has.
    #[must_use]
    pub fn categories(&self) -> usize {
        self.params.categories.max(1)
    }

    /// The knowledge base as quads in the OMRKF ontology (default graph):
    /// every weighted edge a triple plus a blank reifier carrying
    /// `wasn:weight`, as `s p o {| wasn:weight w |}` reads in Turtle.
    /// Reifiers are labelled `_:r0`, `_:r1`, … in generation order, so the
    /// same parameters and seed give the same quads.
    #[must_use]
    pub fn to_quads(&self) -> Vec<Quad> {
        QuadWriter::default().world(self)
    }

    /// The object categories as classes under `omrkf:PhysicalObject`,
    /// and each object typed with its category's: what an object
    /// detector's classes need (`detector.rs`), kept apart so the
    /// identity-level knowledge base stays as it was measured.
    #[must_use]
    pub fn class_quads(&self) -> Vec<Quad> {
        QuadWriter::default().classes(self)
    }

    /// [`World::class_quads`] as Turtle.
    #[must_use]
    pub fn classes_turtle(&self) -> String {
        let mut out = Vec::new();
        crate::rdf_io::write_turtle(&self.class_quads(), &[("w", NAMESPACE)], &mut out)
            .expect("writing to memory cannot fail");
        String::from_utf8(out).expect("Turtle is UTF-8")
    }

    /// The knowledge base as Turtle 1.2 (prefixed, written by oxigraph's
    /// serializer from [`World::to_quads`]). The same parameters and seed
    /// give the same bytes.
    #[must_use]
    pub fn to_turtle(&self) -> String {
        let quads = self.to_quads();
        let mut out = Vec::with_capacity(quads.len() * 80);
        crate::rdf_io::write_turtle(&quads, &[("w", NAMESPACE)], &mut out)
            .expect("writing to memory cannot fail");
        String::from_utf8(out).expect("Turtle is UTF-8")
    }
}

/// Builds the quads of a world: one place for the IRI scheme and the
/// reifier counter.
#[derive(Default)]
struct QuadWriter {
    quads: Vec<Quad>,
    reifiers: usize,
}

impl QuadWriter {
    fn iri(kind: &str, i: usize) -> NamedNode {
        NamedNode::new_unchecked(format!("{NAMESPACE}{kind}{i}"))
    }

    fn plain(&mut self, s: &NamedNode, p: NamedNodeRef<'_>, o: impl Into<Term>) {
        self.quads
            .push(Quad::new(s.clone(), p, o, GraphName::DefaultGraph));
    }

    /// `s p o {| wasn:weight w |}`.
    fn weighted(&mut self, s: &NamedNode, p: NamedNodeRef<'_>, o: &NamedNode, w: f64) {
        self.plain(s, p, o.clone());
        let reifier = BlankNode::new_unchecked(format!("r{}", self.reifiers));
        self.reifiers += 1;
        let triple = Triple::new(s.clone(), p, o.clone());
        self.quads.push(Quad::new(
            reifier.clone(),
            rdf::REIFIES,
            triple,
            GraphName::DefaultGraph,
        ));
        self.quads.push(Quad::new(
            reifier,
            wasn::WEIGHT,
            crate::rdf_io::decimal(w),
            GraphName::DefaultGraph,
        ));
    }

    fn classes(mut self, world: &World) -> Vec<Quad> {
        for k in 0..world.categories() {
            let class = Self::iri("category", k);
            self.plain(&class, rdf::TYPE, rdfs::CLASS);
            self.plain(&class, rdfs::SUB_CLASS_OF, omrkf::PHYSICAL_OBJECT);
        }
        for (i, o) in world.objects.iter().enumerate() {
            let class = Self::iri("category", o.category);
            self.plain(&Self::iri("object", i), rdf::TYPE, class);
        }
        self.quads
    }

    fn world(mut self, world: &World) -> Vec<Quad> {
        let room = |r: usize| Self::iri("room", r);
        let node = |n: usize| Self::iri("node", n);
        let furniture = |f: usize| Self::iri("furniture", f);
        let object = |o: usize| Self::iri("object", o);
        for (r, nodes) in world.rooms.iter().enumerate() {
            self.plain(&room(r), rdf::TYPE, omrkf::ROOM);
            for &n in nodes {
                self.plain(&node(n), rdf::TYPE, omrkf::TOPOLOGICAL_NODE);
                self.weighted(&node(n), omrkf::IN, &room(r), 0.9);
            }
        }
        for &(a, b, w) in &world.links {
            self.weighted(&node(a), omrkf::CONNECTED_TO, &node(b), w);
        }
        for (i, f) in world.furniture.iter().enumerate() {
            self.plain(&furniture(i), rdf::TYPE, omrkf::FURNITURE);
            self.weighted(&furniture(i), omrkf::IN, &room(f.room), 0.9);
            self.weighted(&furniture(i), omrkf::NEAR, &node(f.node), 0.8);
        }
        for (i, o) in world.objects.iter().enumerate() {
            let model = Self::iri("model", i);
            self.plain(&object(i), rdf::TYPE, omrkf::PHYSICAL_OBJECT);
            self.weighted(&object(i), omrkf::ON, &furniture(o.furniture), o.on_weight);
            self.plain(&object(i), omrkf::HAS_FEATURE, model.clone());
            self.plain(&model, rdf::TYPE, omrkf::FEATURE);
            for e in &o.features {
                self.plain(&model, omrkf::ELEMENT, Literal::new_simple_literal(e));
            }
            for &(p, other, w) in &o.relations {
                let p = match p {
                    Placement::Left => omrkf::LEFT,
                    Placement::Behind => omrkf::BEHIND,
                };
                self.weighted(&object(i), p, &object(other), w);
            }
        }
        self.quads
    }
}

fn round(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

/// The world's wASN as an undirected weighted graph on dense ids, in
/// generation order (rooms, then their nodes, furniture and objects), which
/// keeps neighbours close; edges both ways, as the engine spreads them.
impl World {
    /// `(node count, directed edges)`.
    #[must_use]
    pub fn graph(&self) -> (usize, Vec<(u32, u32, f32)>) {
        let rooms = self.rooms.len();
        let nodes = self.nodes.len();
        let furniture = self.furniture.len();
        let room_id = |r: usize| r as u32;
        let node_id = |n: usize| (rooms + n) as u32;
        let furniture_id = |f: usize| (rooms + nodes + f) as u32;
        let object_id = |o: usize| (rooms + nodes + furniture + o) as u32;
        let mut edges = Vec::new();
        let mut both = |a: u32, b: u32, w: f64| {
            edges.push((a, b, w as f32));
            edges.push((b, a, w as f32));
        };
        for (n, node) in self.nodes.iter().enumerate() {
            both(node_id(n), room_id(node.room), 0.9);
        }
        for &(a, b, w) in &self.links {
            both(node_id(a), node_id(b), w);
        }
        for (f, fu) in self.furniture.iter().enumerate() {
            both(furniture_id(f), room_id(fu.room), 0.9);
            both(furniture_id(f), node_id(fu.node), 0.8);
        }
        for (o, ob) in self.objects.iter().enumerate() {
            both(object_id(o), furniture_id(ob.furniture), ob.on_weight);
            for &(_, other, w) in &ob.relations {
                both(object_id(o), object_id(other), w);
            }
        }
        (rooms + nodes + furniture + self.objects.len(), edges)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_parameters_and_seed_give_the_same_bytes() {
        let params = WorldParams::rooms(6, 9);
        let (a, b) = (World::generate(params), World::generate(params));
        assert_eq!(a.to_quads(), b.to_quads());
        assert_eq!(a.to_turtle().as_bytes(), b.to_turtle().as_bytes());
        let other = World::generate(WorldParams::rooms(6, 10));
        assert_ne!(a.to_turtle(), other.to_turtle());
    }

    #[test]
    fn the_turtle_is_prefixed_and_weighted() {
        let ttl = World::generate(WorldParams::rooms(2, 1)).to_turtle();
        assert!(ttl.starts_with("@prefix"), "{ttl}");
        assert!(
            ttl.contains("omrkf:in") && ttl.contains("wasn:weight 0.9"),
            "{ttl}"
        );
        let quads: Vec<Quad> =
            oxigraph::io::RdfParser::from_format(oxigraph::io::RdfFormat::Turtle)
                .for_slice(ttl.as_bytes())
                .collect::<Result<_, _>>()
                .unwrap();
        assert_eq!(
            quads.len(),
            World::generate(WorldParams::rooms(2, 1)).to_quads().len()
        );
    }
}
