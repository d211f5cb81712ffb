//! `wasn bench load`: `wasn load` against oxigraph's bulk loader alone on
//! the same generated file, each in a child process of its own so that its
//! peak RSS is its own (`wait4`'s `ru_maxrss`), and the parse alone (what
//! a second, validating pass over the files would add).

use super::WorkloadError;
use super::world::{World, WorldParams};
use oxigraph::io::{RdfFormat, RdfParser};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// What a child of the bench does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Alone {
    /// oxigraph's bulk loader with its defaults, as `oxigraph load` runs it.
    Oxigraph,
    /// The Turtle parser alone, counting quads.
    Parse,
}

/// One row of the load table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadRow {
    /// Rooms of the generated world.
    pub rooms: usize,
    /// Quads in the file.
    pub quads: usize,
    /// The file's size, MiB.
    pub file_mib: f64,
    /// `wasn load` (parse, check, atomic bulk load), seconds, whole process.
    pub wasn_s: f64,
    /// Its peak RSS, MiB.
    pub wasn_rss_mib: f64,
    /// oxigraph's bulk loader alone on the same file, seconds.
    pub oxigraph_s: f64,
    /// Its peak RSS, MiB.
    pub oxigraph_rss_mib: f64,
    /// Parsing the file alone, seconds.
    pub parse_s: f64,
    /// Throughput ratio wasn / oxigraph (1.0 = as fast).
    pub ratio: f64,
}

/// A finished child: seconds and peak RSS in MiB, and its standard output.
struct Ran {
    seconds: f64,
    rss_mib: f64,
    stdout: String,
}

/// Runs `command` to its end, measuring it.
fn measure(mut command: Command) -> Result<Ran, WorkloadError> {
    let start = Instant::now();
    let child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()?;
    let pid = i32::try_from(child.id()).map_err(std::io::Error::other)?;
    let mut stdout = String::new();
    if let Some(mut pipe) = child.stdout {
        std::io::Read::read_to_string(&mut pipe, &mut stdout)?;
    }
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value of a plain C struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: wait4 on our own child's pid, writing into the two locals;
    // the Child handle is not waited on again.
    let waited = unsafe { libc::wait4(pid, &raw mut status, 0, &raw mut usage) };
    if waited != pid {
        return Err(std::io::Error::last_os_error().into());
    }
    let seconds = start.elapsed().as_secs_f64();
    if !libc::WIFEXITED(status) || libc::WEXITSTATUS(status) != 0 {
        return Err(WorkloadError::Baseline(
            format!("{command:?} failed ({status})").into(),
        ));
    }
    Ok(Ran {
        seconds,
        // ru_maxrss is in KiB on Linux.
        rss_mib: usage.ru_maxrss as f64 / 1024.0,
        stdout,
    })
}

/// Measures one world size: writes the file `wasn generate --rooms
/// <rooms>` writes, then runs `exe load`, `exe bench load-alone
/// --what oxigraph` and `--what parse` on it, each into a fresh store.
///
/// # Errors
/// IO failures, or a child that fails.
pub fn load_row(exe: &Path, dir: &Path, rooms: usize) -> Result<LoadRow, WorkloadError> {
    let file = dir.join(format!("world-{rooms}.ttl"));
    std::fs::write(
        &file,
        World::generate(WorldParams::rooms(rooms, 1)).to_turtle(),
    )?;
    let file_mib = std::fs::metadata(&file)?.len() as f64 / f64::from(1 << 20);
    let alone = |what: &str, store: &Path| {
        let mut c = Command::new(exe);
        c.args(["bench", "load-alone", "--what", what, "--file"])
            .arg(&file)
            .arg("--into")
            .arg(store);
        c
    };
    let parse = measure(alone("parse", &dir.join("unused")))?;
    let quads = parse.stdout.trim().parse().unwrap_or(0);
    let mut ours = Command::new(exe);
    let store = dir.join(format!("wasn-{rooms}"));
    ours.arg("--store").arg(&store).arg("load").arg(&file);
    ours.env_remove("WASN_STORE").env_remove("WASN_TEST_KILL_AT");
    let wasn = measure(ours)?;
    let theirs = measure(alone("oxigraph", &dir.join(format!("oxigraph-{rooms}"))))?;
    for done in [store, dir.join(format!("oxigraph-{rooms}")), file] {
        let _ = std::fs::remove_dir_all(&done).or_else(|_| std::fs::remove_file(&done));
    }
    Ok(LoadRow {
        rooms,
        quads,
        file_mib,
        wasn_s: wasn.seconds,
        wasn_rss_mib: wasn.rss_mib,
        oxigraph_s: theirs.seconds,
        oxigraph_rss_mib: theirs.rss_mib,
        parse_s: parse.seconds,
        ratio: theirs.seconds / wasn.seconds,
    })
}

/// The child's side: `what` on `file`, into a fresh store at `into`;
/// the quads it read, for `Alone::Parse`.
///
/// # Errors
/// IO, parse and store failures.
pub fn alone(what: Alone, file: &PathBuf, into: &Path) -> Result<usize, WorkloadError> {
    let reader = std::io::BufReader::new(std::fs::File::open(file)?);
    let baseline = |e: Box<dyn std::error::Error + Send + Sync>| WorkloadError::Baseline(e);
    match what {
        Alone::Parse => {
            let mut n = 0;
            for q in RdfParser::from_format(RdfFormat::Turtle).for_reader(reader) {
                q.map_err(|e| baseline(e.into()))?;
                n += 1;
            }
            Ok(n)
        }
        Alone::Oxigraph => {
            let store = oxigraph::store::Store::open(into).map_err(|e| baseline(e.into()))?;
            let mut loader = store.bulk_loader();
            loader
                .load_from_reader(RdfParser::from_format(RdfFormat::Turtle), reader)
                .map_err(|e| baseline(e.into()))?;
            loader.commit().map_err(|e| baseline(e.into()))?;
            Ok(0)
        }
    }
}
