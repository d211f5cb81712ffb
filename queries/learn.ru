# eq. (12) applied on the server, to the weight stored at that moment:
# w <- clamp(w + eta (t - w A)) on every reifier of each triple, with its
# time and episode. Run as ONE update, so every change of an outcome is one
# write transaction and two robots that learn at once both count.
# A row may also carry ?before and ?after, the learner's own computation:
# when the stored weight is still ?before, it becomes ?after exactly (the
# same double the embedded store would write); otherwise the increment
# applies to what another robot wrote meanwhile.
# Inputs: the rows ?s ?p ?o ?t ?a ?eta ?before ?after ?time ?episode, added
# as a VALUES block in the algebra (src/store/learn.rs). Outputs: none (the
# reifiers' new wasn:weight, wasn:updatedAt, wasn:episode).
PREFIX wasn: <https://w3id.org/wasn#>
PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
DELETE { ?r wasn:weight ?w ; wasn:updatedAt ?old_time ; wasn:episode ?old_episode }
INSERT { ?r wasn:weight ?new ; wasn:updatedAt ?time ; wasn:episode ?episode }
WHERE {
  ?r rdf:reifies <<( ?s ?p ?o )>> ; wasn:weight ?w .
  OPTIONAL { ?r wasn:updatedAt ?old_time }
  OPTIONAL { ?r wasn:episode ?old_episode }
  BIND(?w + ?eta * (?t - ?w * ?a) AS ?raw)
  BIND(IF(?raw < 0, 0.0e0, IF(?raw > 1, 1.0e0, ?raw)) AS ?clamped)
  BIND(IF(BOUND(?before) && ?w = ?before, ?after, ?clamped) AS ?new)
  # A weight is never deleted without its successor.
  FILTER(BOUND(?new))
}
