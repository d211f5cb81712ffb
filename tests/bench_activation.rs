//! `wasn bench activation`: every node order in the table, the edge
//! lists it writes in the form `benches/scipy_csr.py` reads, and scipy's
//! times in the same run (`scripts/setup-tests.sh` installs scipy).

use assert_cmd::Command;

type Result = std::result::Result<(), Box<dyn std::error::Error>>;

fn python_has_scipy() -> bool {
    std::process::Command::new(wasn::workload::tools::python())
        .args(["-c", "import numpy, scipy.sparse"])
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn the_table_has_every_order_and_scipy_in_the_same_run() -> Result {
    let dir = tempfile::tempdir()?;
    let lists = dir.path().join("lists");
    let out = Command::cargo_bin("wasn")?
        .args([
            "bench",
            "activation",
            "--edges",
            "3000",
            "--runs",
            "1",
            "--peer-scipy",
        ])
        .arg("--edge-lists")
        .arg(&lists)
        .output()?;
    let text = String::from_utf8(out.stdout)?;
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for order in ["given", "BFS", "RCM", "degree", "clusters", "shuffled"] {
        assert!(
            text.contains(&format!(" {order} ")),
            "no {order} row:\n{text}"
        );
    }
    // Each list: a u64 node count, then 12 bytes per edge.
    for graph in ["random", "world"] {
        for order in ["given", "best"] {
            let file = lists.join(format!("{graph}-3000-{order}.bin"));
            let bytes = std::fs::read(&file)?;
            let n = u64::from_le_bytes(bytes[..8].try_into()?);
            assert!(n > 0 && (bytes.len() - 8) % 12 == 0, "{}", file.display());
            let edges = (bytes.len() - 8) / 12;
            assert!(edges > 1000, "{}: {edges} edges", file.display());
            for e in bytes[8..].chunks_exact(12) {
                let from = u32::from_le_bytes(e[..4].try_into()?);
                let to = u32::from_le_bytes(e[4..8].try_into()?);
                assert!(u64::from(from) < n && u64::from(to) < n);
            }
        }
    }
    assert!(
        python_has_scipy(),
        "this test compares with scipy: `{}` installs it",
        wasn::workload::tools::SETUP
    );
    assert!(!text.contains("scipy: not run"), "{text}");
    Ok(())
}
