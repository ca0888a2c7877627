//! The command-line tool around files and processes, as Unix tools behave: `-o -`, FIFOs,
//! devices and symlinks as outputs, outputs equal to inputs, outputs checked before the run,
//! temporary files removed on failure and on SIGINT, a closed pipe.
#![cfg(unix)]

mod common;

use common::{bin, example, stderr};
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn scenario() -> String {
    example("consistent-h1.toml").to_str().unwrap().to_owned()
}

/// `tdfilter ARGS...` with standard input closed (`/dev/null`), run to its end.
fn run(args: &[&str]) -> std::process::Output {
    bin().args(args).stdin(Stdio::null()).output().unwrap()
}

/// Names in `dir` (temporary files start with a dot).
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo");
}

#[test]
fn dash_is_standard_output() {
    let a = run(&["simulate", &scenario(), "-o", "-"]);
    let b = run(&["simulate", &scenario()]);
    assert!(a.status.success(), "{}", stderr(&a));
    assert!(a.stdout.starts_with(b"t,x1,"));
    assert_eq!(a.stdout, b.stdout);
}

#[test]
fn a_fifo_is_written_in_place_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("rows");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut s = String::new();
            std::fs::File::open(fifo)
                .unwrap()
                .read_to_string(&mut s)
                .unwrap();
            s
        })
    };
    let o = run(&["simulate", &scenario(), "-o", fifo.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = reader.join().unwrap();
    assert!(text.starts_with("t,x1,") && text.lines().count() > 100);
    use std::os::unix::fs::FileTypeExt;
    let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(kind.is_fifo(), "the FIFO is still a FIFO");
    assert_eq!(entries(dir.path()), vec!["rows"], "no temporary file left");
}

#[test]
fn a_character_device_is_written_in_place() {
    // /dev/null must stay the device (as root, a rename over it would replace it).
    let o = run(&["simulate", &scenario(), "-o", "/dev/null"]);
    assert!(o.status.success(), "{}", stderr(&o));
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn a_symlink_is_followed_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("data.csv");
    std::fs::write(&target, "old").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink("data.csv", &link).unwrap();
    let o = run(&["simulate", &scenario(), "-o", link.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    let written = std::fs::read_to_string(&target).unwrap();
    assert!(
        written.starts_with("t,x1,"),
        "the link's target was replaced"
    );
    assert_eq!(entries(dir.path()), vec!["data.csv", "link.csv"]);
}

#[test]
fn an_output_that_is_an_input_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("obs.csv");
    let o = run(&["simulate", &scenario(), "-o", obs.to_str().unwrap()]);
    assert!(o.status.success());
    let before = std::fs::read(&obs).unwrap();
    // the same file, and the same file through another name (a hard link)
    let hard = dir.path().join("hard.csv");
    std::fs::hard_link(&obs, &hard).unwrap();
    for out in [&obs, &hard] {
        let o = run(&[
            "filter",
            &scenario(),
            "--observations",
            obs.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(
            stderr(&o).contains("refusing to overwrite an input"),
            "{}",
            stderr(&o)
        );
        assert_eq!(
            std::fs::read(&obs).unwrap(),
            before,
            "the input is untouched"
        );
    }
    // -o equal to --plot
    let fig = dir.path().join("same");
    let o = run(&[
        "simulate",
        &scenario(),
        "-o",
        fig.to_str().unwrap(),
        "--plot",
        fig.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("are the same file"), "{}", stderr(&o));
    assert!(!fig.exists());
    // -o onto the scenario itself
    let copy = dir.path().join("s.toml");
    std::fs::copy(example("consistent-h1.toml"), &copy).unwrap();
    let o = run(&[
        "simulate",
        copy.to_str().unwrap(),
        "-o",
        copy.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert_eq!(
        std::fs::read(&copy).unwrap(),
        std::fs::read(example("consistent-h1.toml")).unwrap()
    );
}

#[test]
fn every_output_location_is_checked_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("a.csv");
    // a plot into a directory that does not exist: nothing is written, not even a.csv
    let o = run(&[
        "simulate",
        &scenario(),
        "-o",
        csv.to_str().unwrap(),
        "--plot",
        dir.path().join("nodir/f.svg").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    assert!(!csv.exists());
    // -o DIR
    let o = run(&["simulate", &scenario(), "-o", dir.path().to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("is a directory"), "{}", stderr(&o));
    assert!(
        entries(dir.path()).is_empty(),
        "no temporary file left: {:?}",
        entries(dir.path())
    );
}

/// A run of a few seconds (a particle filter of 5,000 particles over 4,000 steps) gets
/// `signal` once its temporary file exists: it exits with `code` and leaves nothing behind.
fn signal_mid_run_removes_the_temporary_file(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("big.csv");
    let mut child = bin()
        .args([
            "simulate",
            &scenario(),
            "--estimator",
            "pf",
            "--particles",
            "5000",
            "-o",
            out.to_str().unwrap(),
        ])
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // wait until the temporary file exists (the run has started writing), then signal
    let start = Instant::now();
    while entries(dir.path()).is_empty() && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!entries(dir.path()).is_empty(), "the run started writing");
    let ok = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(code), "128 + SIG{signal}");
    assert!(
        entries(dir.path()).is_empty(),
        "left behind: {:?}",
        entries(dir.path())
    );
}

#[test]
fn sigint_mid_run_removes_the_temporary_file() {
    signal_mid_run_removes_the_temporary_file("INT", 130);
}

#[test]
fn sighup_mid_run_removes_the_temporary_file() {
    signal_mid_run_removes_the_temporary_file("HUP", 129);
}

#[test]
fn a_closed_pipe_ends_quietly() {
    for args in [
        vec!["extend", "SCENARIO"],
        vec!["simulate", "SCENARIO"],
        vec!["compare", "SCENARIO", "--runs", "2", "--filters", "paper"],
    ] {
        let args: Vec<String> = args
            .iter()
            .map(|a| {
                if *a == "SCENARIO" {
                    scenario()
                } else {
                    a.to_string()
                }
            })
            .collect();
        let mut child = bin()
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // read one byte, then close the pipe (as `| head -c 1` does)
        let mut stdout = child.stdout.take().unwrap();
        let mut one = [0u8; 1];
        stdout.read_exact(&mut one).unwrap();
        drop(stdout);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(out.status.success(), "{args:?}: {:?} {err}", out.status);
    }
}

#[test]
fn outputs_get_ordinary_permissions() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let new = dir.path().join("new.csv");
    let o = run(&["simulate", &scenario(), "-o", new.to_str().unwrap()]);
    assert!(o.status.success());
    let mode = std::fs::metadata(&new).unwrap().permissions().mode() & 0o777;
    assert!(
        mode & 0o044 != 0 || mode == 0o600 && umask_is_private(),
        "mode {mode:o}"
    );
    // a replaced file keeps its mode
    std::fs::set_permissions(&new, std::fs::Permissions::from_mode(0o640)).unwrap();
    let o = run(&["simulate", &scenario(), "-o", new.to_str().unwrap()]);
    assert!(o.status.success());
    assert_eq!(
        std::fs::metadata(&new).unwrap().permissions().mode() & 0o777,
        0o640
    );
}

/// Whether this process's umask hides the file from group and others (then 0600 is right).
fn umask_is_private() -> bool {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("probe");
    std::fs::File::create(&f).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(&f).unwrap().permissions().mode() & 0o044 == 0
}

/// Run `tdfilter ARGS` under a shell with a file-size limit of `kib` KiB (writes past it
/// fail with EFBIG, SIGXFSZ ignored): a disk that fills up mid-run.
fn with_file_limit(kib: u32, args: &[&str]) -> std::process::Output {
    let mut script = format!(
        "trap '' XFSZ; ulimit -f {}; exec \"$0\"",
        kib * 2 // ulimit -f counts 512-byte blocks
    );
    for i in 1..=args.len() {
        script.push_str(&format!(" \"${}\"", i));
    }
    Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_tdfilter"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn a_full_disk_never_replaces_the_previous_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("precious.csv");
    std::fs::write(&out, "precious\n").unwrap();
    let sim = dir.path().join("sim.csv");
    assert!(
        run(&["simulate", &scenario(), "-o", sim.to_str().unwrap()])
            .status
            .success()
    );
    for args in [
        vec!["simulate", &scenario(), "-o", out.to_str().unwrap()],
        vec![
            "filter",
            &scenario(),
            "--observations",
            sim.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
    ] {
        let args: Vec<&str> = args.iter().map(|s| s.as_ref()).collect();
        let o = with_file_limit(48, &args);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains("cannot write"), "{args:?}: {err}");
        assert!(!err.contains("record is refused"), "{args:?}: {err}");
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "precious\n",
            "{args:?}"
        );
        let left: Vec<String> = entries(dir.path())
            .into_iter()
            .filter(|e| e.ends_with(".tmp"))
            .collect();
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
}

#[test]
fn a_closed_standard_error_is_not_a_panic() {
    // a record with gaps: the missing-sample count and the summary both go to stderr
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("obs.csv");
    std::fs::write(&obs, "t,y1\n0.0,1.0\n0.01,\n0.03,2.0\n").unwrap();
    let feedback = example("delayed-feedback.toml");
    for args in [
        vec!["simulate", &scenario(), "-o", "/dev/null"],
        vec![
            "filter",
            feedback.to_str().unwrap(),
            "--observations",
            obs.to_str().unwrap(),
            "-o",
            "/dev/null",
        ],
        vec![
            "fit",
            feedback.to_str().unwrap(),
            "--observations",
            obs.to_str().unwrap(),
            "--delay",
            "1.0:1.1",
        ],
    ] {
        let mut child = bin()
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stderr.take()); // the reader of stderr is gone
        let status = child.wait().unwrap();
        assert_ne!(status.code(), Some(101), "{args:?}: a panic");
        assert!(status.code().is_some(), "{args:?}: killed by {status:?}");
    }
}

#[test]
fn a_record_from_a_fifo_or_standard_input_is_read_once() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec.csv");
    let feedback = example("delayed-feedback.toml");
    let s = feedback.to_str().unwrap();
    assert!(
        run(&["simulate", s, "-o", rec.to_str().unwrap()])
            .status
            .success()
    );
    let from_file = run(&["filter", s, "--observations", rec.to_str().unwrap()]);
    assert!(from_file.status.success(), "{}", stderr(&from_file));
    let bytes = std::fs::read(&rec).unwrap();
    // standard input, as `-` and as /dev/stdin
    for name in ["-", "/dev/stdin"] {
        let mut child = bin()
            .args(["filter", s, "--observations", name])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut input = child.stdin.take().unwrap();
        let data = bytes.clone();
        let writer = std::thread::spawn(move || {
            use std::io::Write;
            input.write_all(&data).unwrap();
        });
        let o = child.wait_with_output().unwrap();
        writer.join().unwrap();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert_eq!(o.stdout, from_file.stdout, "{name}");
    }
    // a FIFO
    let fifo = dir.path().join("rec.fifo");
    mkfifo(&fifo);
    let f = fifo.clone();
    let data = bytes.clone();
    let writer = std::thread::spawn(move || std::fs::write(&f, data).unwrap());
    let o = run(&["filter", s, "--observations", fifo.to_str().unwrap()]);
    writer.join().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(o.stdout, from_file.stdout);
    // and no spooled copy is left behind
    let tmp = std::env::temp_dir();
    assert!(
        !std::fs::read_dir(&tmp)
            .unwrap()
            .filter_map(|e| e.ok())
            .any(|e| e
                .file_name()
                .to_string_lossy()
                .starts_with(".tdfilter-record.")
                && e.metadata().is_ok_and(|m| m.len() == bytes.len() as u64)),
        "a spooled record was left in {}",
        tmp.display()
    );
}

#[test]
fn two_outputs_on_standard_output_are_refused() {
    let o = run(&["simulate", &scenario(), "--plot", "-", "-o", "-"]);
    assert!(!o.status.success());
    assert!(o.stdout.is_empty(), "nothing written");
    assert!(
        stderr(&o).contains("both standard output"),
        "{}",
        stderr(&o)
    );
}
