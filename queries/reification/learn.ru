# learn.ru for a server holding RDF 1.1 reification: eq. (12) applied on
# the server to the weight stored at that moment, on every rdf:Statement
# naming each triple (rdf:subject/predicate/object), with its time and
# episode. ONE update: every change of an outcome is one write transaction.
# A row may also carry ?before and ?after (the learner's own computation):
# when the stored weight is still ?before, it becomes ?after exactly.
# Plain SPARQL 1.1: the caller puts the VALUES block first in the WHERE
# group (src/store/learn.rs), so the BINDs below see its columns.
# Inputs: the rows ?s ?p ?o ?t ?a ?eta ?before ?after ?time ?episode.
# Outputs: none (the statements' new wasn:weight, wasn:updatedAt,
# wasn:episode).
PREFIX wasn: <https://w3id.org/wasn#>
PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
DELETE { ?r wasn:weight ?w ; wasn:updatedAt ?old_time ; wasn:episode ?old_episode }
INSERT { ?r wasn:weight ?new ; wasn:updatedAt ?time ; wasn:episode ?episode }
WHERE {
  ?r rdf:subject ?s ; rdf:predicate ?p ; rdf:object ?o ; wasn:weight ?w .
  OPTIONAL { ?r wasn:updatedAt ?old_time }
  OPTIONAL { ?r wasn:episode ?old_episode }
  BIND(?w + ?eta * (?t - ?w * ?a) AS ?raw)
  BIND(IF(?raw < 0, 0.0e0, IF(?raw > 1, 1.0e0, ?raw)) AS ?clamped)
  BIND(IF(BOUND(?before) && ?w = ?before, ?after, ?clamped) AS ?new)
  # A weight is never deleted without its successor.
  FILTER(BOUND(?new))
}
