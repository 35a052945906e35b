//! `determinism`: the same scenario run with 1 and with 2 threads, and run with an interruption at a checkpoint
//! followed by `resume`, must end in bit-identical states (the state hash covers positions, velocities, spins,
//! contact and bond states, walls, time).

use super::{Check, Report};
use crate::app::run::{self, Outcome, RunOptions};

fn scenario_text() -> String {
    let mut sc = super::servo::small_specimen(0.006);
    for s in &mut sc.stages {
        s.cycles = s.cycles.min(3000);
    }
    sc.output.checkpoint_every = 0;
    toml::to_string(&sc).expect("scenario serialises")
}

fn hash(o: Outcome) -> String {
    match o {
        Outcome::Finished(s) => s.state_hash,
        Outcome::Interrupted { cycle } => format!("interrupted at {cycle}"),
    }
}

pub fn report() -> anyhow::Result<Report> {
    let dir = tempfile::tempdir()?;
    let file = dir.path().join("det.toml");
    std::fs::write(&file, scenario_text())?;
    let go = |threads: usize, out: &str, stop_at: Option<u64>| -> anyhow::Result<Outcome> {
        let opts = RunOptions {
            out: dir.path().join(out),
            quiet: true,
            stop_at,
            stop_before_stage: None,
            threads,
        };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
        pool.install(|| run::run_file(&file, &opts))
    };
    let h1 = hash(go(1, "t1", None)?);
    let h2 = hash(go(2, "t2", None)?);
    let stopped = go(2, "cp", Some(2500))?;
    let was_stopped = matches!(stopped, Outcome::Interrupted { cycle: 2500 });
    let opts = RunOptions {
        out: dir.path().join("cp"),
        quiet: true,
        stop_at: None,
        stop_before_stage: None,
        threads: 1,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let h3 = hash(pool.install(|| run::resume(&dir.path().join("cp"), &opts))?);
    let mut checks = vec![Check::boolean(
        "run stopped at cycle 2500 with a checkpoint".into(),
        was_stopped,
    )];
    checks.push(Check::boolean(format!("1 thread {h1} = 2 threads {h2}"), h1 == h2));
    checks.push(Check::boolean(
        format!("uninterrupted {h1} = stopped and resumed {h3}"),
        h1 == h3,
    ));
    Ok(Report::new("determinism", checks))
}
