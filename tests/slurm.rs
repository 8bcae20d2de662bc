//! The render farm: a single-node Slurm started on this machine (`scripts/slurm/local-cluster`:
//! munged, slurmctld and slurmd on localhost, state in a scratch folder), a 4-task array of part
//! renders and the merge (`scripts/slurm/submit`, the README's recipe), one task requeued while it
//! renders. The merged image must be bitwise the one-process render, and a failing array must
//! leave no image. Skipped, with the reason printed, only where Slurm cannot start (not root).

use crate::util::{assert_bitwise_equal, header_passes, radiant, s, scratch, text};
use radiant::film::Checkpoint;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Status `local-cluster start` exits with where Slurm cannot start.
const CANNOT_START: i32 = 77;

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scripts/slurm")
        .join(name)
}

/// The running cluster; dropping it cancels every job and stops the daemons.
struct Cluster {
    dir: PathBuf,
}

impl Cluster {
    /// Starts Slurm in `dir` (bounded: 10 minutes for apt-get, 60 s for the node to come up),
    /// or returns why it cannot start here.
    fn start(dir: &Path) -> Result<Cluster, String> {
        let o = Command::new("timeout")
            .args(["600", s(&script("local-cluster")), "start", s(dir)])
            .output()
            .expect("timeout(1) runs");
        match o.status.code() {
            Some(0) => Ok(Cluster {
                dir: dir.to_path_buf(),
            }),
            Some(CANNOT_START) => Err(text(&o)),
            _ => {
                // Whatever did start is stopped before failing.
                drop(Cluster {
                    dir: dir.to_path_buf(),
                });
                panic!("Slurm did not start: {}", text(&o));
            }
        }
    }

    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }

    /// A Slurm client command against this cluster; its stdout.
    fn client(&self, program: &str, args: &[&str]) -> String {
        let o = Command::new("timeout")
            .arg("30")
            .arg(program)
            .args(args)
            .env("SLURM_CONF", self.conf())
            .output()
            .expect("slurm client runs");
        assert!(o.status.success(), "{program} {args:?}: {}", text(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// `scripts/slurm/submit --wait` with the test's radiant binary, stdout piped.
    fn submit(&self, args: &[&str]) -> Child {
        Command::new(script("submit"))
            .arg("--wait")
            .args(args)
            .env("SLURM_CONF", self.conf())
            .env("RADIANT", env!("CARGO_BIN_EXE_radiant"))
            .env("RADIANT_CHECKPOINT_INTERVAL", "0")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("submit runs")
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let stopped = Command::new("timeout")
            .args(["120", s(&script("local-cluster")), "stop", s(&self.dir)])
            .status();
        if !matches!(stopped, Ok(s) if s.success()) {
            eprintln!(
                "warning: local-cluster stop {}: {stopped:?}",
                self.dir.display()
            );
        }
    }
}

/// Polls `ready` every 10 ms until it returns something, failing after `limit` (a hang guard:
/// nothing is asserted about time).
fn poll<T>(what: &str, limit: Duration, mut ready: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + limit;
    loop {
        if let Some(v) = ready() {
            return v;
        }
        assert!(Instant::now() < deadline, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Waits for `child` (bounded: killed and failed after `limit`). Its success and stderr.
fn finish(mut child: Child, limit: Duration) -> (bool, String) {
    let deadline = Instant::now() + limit;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the submission did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    (status.success(), err)
}

#[test]
fn a_slurm_array_render_with_a_requeued_task_merges_to_the_one_process_image_bitwise() {
    let dir = scratch("slurm");
    let cluster = match Cluster::start(&dir.join("cluster")) {
        Ok(c) => c,
        Err(reason) => {
            eprintln!("SKIPPED (Slurm cannot start on this machine): {reason}");
            return;
        }
    };
    let out = dir.join("out");
    let merged = out.join("merged.exr");
    let render = ["--resolution", "48x48", "--seed", "1", "--threads", "1"];
    let mut child = cluster.submit(
        &[
            &["4", s(&out), s(&merged), "cornell-box", "128"][..],
            &render[..],
        ]
        .concat(),
    );
    let mut first = String::new();
    BufReader::new(child.stdout.as_mut().expect("stdout"))
        .read_line(&mut first)
        .unwrap();
    let array = first
        .strip_prefix("array ")
        .unwrap_or_else(|| panic!("submit printed {first:?}"))
        .trim()
        .to_string();

    // Task 1 is requeued (Slurm stops it with SIGTERM) once its checkpoint holds a pass and
    // before its part is written; the rerun resumes from the checkpoint.
    let (ckpt, part) = (out.join("part-1-of-4.ckpt"), out.join("part-1-of-4.rpart"));
    let at = poll(
        "task 1's first checkpoint",
        Duration::from_secs(180),
        || {
            Checkpoint::read(&ckpt)
                .ok()
                .map(|c| c.film.passes())
                .filter(|&p| p > 0)
        },
    );
    assert!(
        !part.exists(),
        "task 1 finished before it could be requeued (at pass {at})"
    );
    let task = format!("{array}_1");
    cluster.client("scontrol", &["requeue", &task]);
    // A requeued job waits before it may start again; make it eligible now.
    poll("task 1 pending again", Duration::from_secs(60), || {
        let state = cluster.client("squeue", &["-h", "-j", &task, "-o", "%T"]);
        (state.trim() == "PENDING").then_some(())
    });
    cluster.client(
        "scontrol",
        &["update", &format!("JobId={task}"), "StartTime=now"],
    );

    let (success, log) = finish(child, Duration::from_secs(400));
    let task_log = std::fs::read_to_string(out.join("part-1.log")).unwrap_or_default();
    assert!(
        success,
        "the array or the merge failed: {log}\n--- task 1:\n{task_log}"
    );
    assert!(
        task_log.contains("restart 1, --resume") && task_log.contains("resumed from"),
        "task 1 was not resumed after its requeue:\n{task_log}"
    );

    let single = dir.join("single.exr");
    let o = radiant()
        .args([
            "render",
            "cornell-box",
            "--spp",
            "128",
            "--progress",
            "none",
            "-o",
            s(&single),
        ])
        .args(render)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_bitwise_equal(&merged, &single);
    assert_eq!(header_passes(&merged), 128);

    // A failing array (every task refuses its arguments) cancels the merge: no image at all.
    let bad = dir.join("bad");
    let bad_image = bad.join("merged.exr");
    let child = cluster.submit(&[
        "4",
        s(&bad),
        s(&bad_image),
        "cornell-box",
        "128",
        "--resolution",
        "0x0",
    ]);
    let (success, log) = finish(child, Duration::from_secs(300));
    assert!(!success, "a failed array reported success: {log}");
    assert!(!bad_image.exists(), "a failed array left an image");
    drop(cluster);
}
