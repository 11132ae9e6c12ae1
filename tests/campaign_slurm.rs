//! `ejecta campaign slurm --submit` against a real SLURM: munge, slurmctld and slurmd on this
//! one node (`.ci/slurm`, after shared/reference/slurm-single-node.md), a tiny shock-tube
//! campaign submitted as a job array, one array task cancelled, the rest resubmitted, and the
//! collected table compared with the one a local `campaign run` of the same plan gives.
//!
//! Needs root and the Debian packages slurm-wlm and munge (`.ci/run` installs them). Without
//! them the test prints why and passes, except under `CI=true`, where it fails.

mod common;

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use common::{ejecta, ok, shock_tube_scenario};

const SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/.ci/slurm");

/// How long the array may take before the test gives up (it needs a few seconds).
const ARRAY_TIMEOUT: Duration = Duration::from_secs(60);

/// A private SLURM controller and node, stopped (by PID) when dropped.
struct Slurm {
    state: tempfile::TempDir,
    conf: PathBuf,
    stopped: bool,
}

/// Two ports nobody listens on now, so that a SLURM on the standard ports is left alone.
fn free_ports() -> (u16, u16) {
    let a = TcpListener::bind("127.0.0.1:0").unwrap();
    let b = TcpListener::bind("127.0.0.1:0").unwrap();
    (
        a.local_addr().unwrap().port(),
        b.local_addr().unwrap().port(),
    )
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

impl Slurm {
    /// Starts the daemons, or returns `None` (after saying why) when this machine cannot run
    /// them and this is not CI.
    fn start() -> Option<Slurm> {
        let check = Command::new("bash")
            .args([SCRIPT, "check"])
            .output()
            .unwrap();
        if !check.status.success() {
            let why = text(&check);
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "CI=true but SLURM cannot run here: {why}"
            );
            eprintln!("SKIPPED campaign_slurm: SLURM cannot run here: {why}");
            return None;
        }
        let state = tempfile::tempdir().unwrap();
        let (ctld, d) = free_ports();
        let up = Command::new("bash")
            .arg(SCRIPT)
            .arg("up")
            .arg(state.path())
            .args([ctld.to_string(), d.to_string()])
            .output()
            .unwrap();
        let mut slurm = Slurm {
            conf: state.path().join("slurm.conf"),
            state,
            stopped: false,
        };
        if !up.status.success() {
            let logs = slurm.logs();
            slurm.stop();
            panic!("SLURM did not start: {}\n{logs}", text(&up));
        }
        Some(slurm)
    }

    /// A SLURM client command (or ejecta) that talks to this controller.
    fn cmd(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// PIDs of the daemons this instance started.
    fn pids(&self) -> Vec<u32> {
        ["slurmctld.pid", "slurmd.pid", "started-munge.pid"]
            .iter()
            .filter_map(|f| std::fs::read_to_string(self.state.path().join(f)).ok())
            .filter_map(|s| s.trim().parse().ok())
            .collect()
    }

    /// The daemons' logs, for failure messages.
    fn logs(&self) -> String {
        ["slurmctld.log", "slurmd.log"]
            .iter()
            .map(|f| {
                let t = std::fs::read_to_string(self.state.path().join("log").join(f))
                    .unwrap_or_default();
                let tail: Vec<&str> = t.lines().rev().take(15).collect();
                format!(
                    "--- {f} (last lines)\n{}",
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// Stops the daemons; returns `.ci/slurm down`'s output when it failed.
    fn stop(&mut self) -> Option<String> {
        self.stopped = true;
        let down = Command::new("bash")
            .arg(SCRIPT)
            .arg("down")
            .arg(self.state.path())
            .output()
            .unwrap();
        (!down.status.success()).then(|| text(&down))
    }

    /// Waits until no task of `job` is pending or running; panics after [`ARRAY_TIMEOUT`].
    fn wait(&self, job: &str) {
        let start = Instant::now();
        loop {
            let out = self
                .cmd("squeue")
                .args(["-h", "-j", job, "-o", "%i %T"])
                .output()
                .unwrap();
            assert!(out.status.success(), "squeue: {}", text(&out));
            let listed = String::from_utf8_lossy(&out.stdout).trim().to_string();
            if listed.is_empty() {
                return;
            }
            assert!(
                start.elapsed() < ARRAY_TIMEOUT,
                "job {job} still queued after {ARRAY_TIMEOUT:?}:\n{listed}\n{}",
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Slurm {
    fn drop(&mut self) {
        // The test stops the daemons itself and checks that step; this is for a failing test.
        if !self.stopped {
            let _ = self.stop();
        }
    }
}

const CAMPAIGN: &str = r#"
base_scenario = "tube.toml"
seed = 5
runs = 3

[parameters.rho_left]
key = "initial[0].left.density_kgm3"
min = 0.5
max = 2.0

[parameters.u_left]
key = "initial[0].left.internal_energy_jkg"
min = 1.0
max = 4.0

[outputs]
kinetic_energy_j = "run.last.kinetic_energy_j"
steps = "run.steps"

[run]
threads_per_run = 1
"#;

/// Header and rows of a table, without `wall_time_s` (the one column that differs between two
/// executions of the same run).
fn comparable(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let drop = header.iter().position(|h| h == "wall_time_s").unwrap();
    let keep = |row: Vec<String>| -> Vec<String> {
        row.into_iter()
            .enumerate()
            .filter(|(i, _)| *i != drop)
            .map(|(_, c)| c)
            .collect()
    };
    let rows = r
        .records()
        .map(|rec| keep(rec.unwrap().iter().map(String::from).collect()))
        .collect();
    (keep(header), rows)
}

/// `campaign slurm DIR --submit`: the job id it prints.
fn submit(slurm: &Slurm, work: &Path, dir: &str) -> String {
    let out = slurm
        .cmd(env!("CARGO_BIN_EXE_ejecta"))
        .args(["campaign", "slurm", dir, "--submit"])
        .current_dir(work)
        .output()
        .unwrap();
    let id = ok(&out).trim().to_string();
    assert!(id.parse::<u64>().is_ok(), "job id `{id}`: {}", text(&out));
    id
}

/// What array task `task` of `job` wrote (its stdout and stderr).
fn task_log(work: &Path, dir: &str, job: &str, task: usize) -> String {
    let path = work.join(dir).join(format!("slurm/slurm-{job}_{task}.out"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_slurm_job_array_resumes_after_a_cancelled_task_and_matches_a_local_run() {
    let Some(mut slurm) = Slurm::start() else {
        return;
    };
    let pids = slurm.pids();
    assert!(pids.len() >= 2, "daemon PIDs: {pids:?}");

    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    std::fs::write(w.join("tube.toml"), shock_tube_scenario(100)).unwrap();
    std::fs::write(w.join("campaign.toml"), CAMPAIGN).unwrap();
    for dir in ["local", "cluster"] {
        ok(&ejecta(
            w,
            &["campaign", "plan", "campaign.toml", "--out", dir],
        ));
    }

    // The array covers runs 0-2. It is submitted held, task 2 is cancelled, and the rest is
    // released, so only runs 0 and 1 finish on any number of cores.
    ok(&slurm
        .cmd(env!("CARGO_BIN_EXE_ejecta"))
        .args(["campaign", "slurm", "cluster"])
        .current_dir(w)
        .output()
        .unwrap());
    let held = slurm
        .cmd("sbatch")
        .args(["--parsable", "--hold", "cluster/submit.sbatch"])
        .current_dir(w)
        .output()
        .unwrap();
    let first = ok(&held).trim().split(';').next().unwrap().to_string();
    assert!(first.parse::<u64>().is_ok(), "job id `{first}`");
    let job_file = std::fs::read_to_string(w.join("cluster/submit.sbatch")).unwrap();
    assert!(job_file.contains("#SBATCH --array=0-2\n"), "{job_file}");
    let exe = Path::new(env!("CARGO_BIN_EXE_ejecta"))
        .canonicalize()
        .unwrap();
    assert!(
        job_file.contains(&format!("exec '{}' campaign run-one", exe.display())),
        "{job_file}"
    );
    ok(&slurm
        .cmd("scancel")
        .arg(format!("{first}_2"))
        .output()
        .unwrap());
    ok(&slurm
        .cmd("scontrol")
        .args(["release", &first])
        .output()
        .unwrap());
    slurm.wait(&first);
    for i in [0, 1] {
        let log = task_log(w, "cluster", &first, i);
        assert!(
            log.contains(&format!("run {i:04} finished in")),
            "task {i}: {log}"
        );
    }
    assert!(!w.join("cluster/runs/0002/summary.toml").exists());
    ok(&ejecta(
        w,
        &["campaign", "collect", "cluster", "--out", "partial.csv"],
    ));
    let (header, rows) = comparable(&w.join("partial.csv"));
    let status = header.iter().position(|h| h == "status").unwrap();
    let statuses: Vec<&str> = rows.iter().map(|r| r[status].as_str()).collect();
    assert_eq!(statuses, ["ok", "ok", "pending"]);

    // Resubmitting lists only the unfinished run.
    let second = submit(&slurm, w, "cluster");
    assert_ne!(second, first);
    let job_file = std::fs::read_to_string(w.join("cluster/submit.sbatch")).unwrap();
    assert!(job_file.contains("#SBATCH --array=2\n"), "{job_file}");
    slurm.wait(&second);
    let log = task_log(w, "cluster", &second, 2);
    assert!(log.contains("run 0002 finished in"), "{log}");
    ok(&ejecta(
        w,
        &["campaign", "collect", "cluster", "--out", "cluster.csv"],
    ));

    // The same plan run locally gives the same table.
    ok(&ejecta(
        w,
        &["campaign", "run", "local", "--jobs", "2", "--quiet"],
    ));
    ok(&ejecta(
        w,
        &["campaign", "collect", "local", "--out", "local.csv"],
    ));
    let (header, cluster) = comparable(&w.join("cluster.csv"));
    let (local_header, local) = comparable(&w.join("local.csv"));
    assert_eq!(header, local_header);
    assert_eq!(cluster.len(), 3);
    assert!(cluster.iter().all(|r| r[status] == "ok"), "{cluster:?}");
    assert_eq!(cluster, local);

    // Only the daemons this test started are stopped, and none survives.
    if let Some(e) = slurm.stop() {
        panic!(".ci/slurm down failed: {e}");
    }
    for pid in pids {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        let state = stat.rsplit(") ").next().and_then(|s| s.split(' ').next());
        assert!(
            stat.is_empty() || state == Some("Z"),
            "daemon {pid} still runs: {stat}"
        );
    }
}
