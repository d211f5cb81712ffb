import org.semanticweb.owlapi.apibinding.OWLManager;
import org.semanticweb.owlapi.model.*;
import java.io.File;
// Loads an OWL file with the OWL API and prints every axiom annotated with
// wasn:weight: its type, its N-Triples-like form and the weight.
public class CountWeights {
  public static void main(String[] a) throws Exception {
    OWLOntologyManager m = OWLManager.createOWLOntologyManager();
    OWLOntology o = m.loadOntologyFromOntologyDocument(new File(a[0]));
    IRI w = IRI.create("https://w3id.org/wasn#weight");
    int n = 0;
    for (OWLAxiom ax : o.getAxioms()) {
      for (OWLAnnotation an : ax.getAnnotations()) {
        if (an.getProperty().getIRI().equals(w)) {
          n++;
          String edge = "";
          if (ax instanceof OWLObjectPropertyAssertionAxiom) {
            OWLObjectPropertyAssertionAxiom op = (OWLObjectPropertyAssertionAxiom) ax;
            edge = "<" + op.getSubject().asOWLNamedIndividual().getIRI() + "> <"
                + op.getProperty().asOWLObjectProperty().getIRI() + "> <"
                + op.getObject().asOWLNamedIndividual().getIRI() + ">";
          }
          System.out.println(ax.getAxiomType() + "\t" + edge + "\t" + an.getValue().asLiteral().get().getLiteral());
        }
      }
    }
    System.out.println("annotated " + n);
  }
}
