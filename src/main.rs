//! wetfoam: the command-line front of the library. Exit statuses are the variants of [`Exit`].

use clap::{Parser, Subcommand};

mod cli;

/// Every exit status of the command line, in one place (README and `sweep --help` list them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i32)]
pub enum Exit {
    /// Everything that was asked for is done.
    Success = 0,
    /// An error; the message is on stderr. Also clap's status for a bad command line is 2.
    Error = 1,
    /// A run or some replicas of a sweep failed, or (`status`, `merge`) the plan is not complete.
    Incomplete = 3,
    /// `check` found fits that moved beyond their tolerance.
    Moved = 4,
    /// Stopped by SIGTERM/SIGINT/SIGHUP after checkpointing: rerun the same command to resume.
    Checkpointed = wetfoam::sweep::checkpointed::EXIT_CHECKPOINTED,
}

#[derive(Parser, Debug)]
#[command(
    name = "wetfoam",
    version = env!("WETFOAM_VERSION"),
    about = "Durian's bubble model of wet foams with gas-diffusion coarsening",
    after_help = "The model as implemented, its units (length, F0, mechanical time, t*) and defaults: docs/model.md.\nThe tables: results-schema/ (or `wetfoam schema`). Exit statuses: see `wetfoam sweep --help` and README."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Prepare and coarsen one replica; write its tables as Parquet.
    Run(cli::run::RunArgs),
    /// Print the replicas a sweep manifest expands into, without running.
    Plan(cli::plan::PlanArgs),
    /// Run the replicas of a sweep manifest that are not complete yet.
    Sweep(cli::sweep::SweepArgs),
    /// Merge a sharded sweep: the manifest copy and the runs table from every shard's parts.
    Merge(cli::merge::MergeArgs),
    /// Write (and with --submit, submit) Slurm job-array scripts for a sweep.
    Slurm(cli::slurm::SlurmArgs),
    /// Summarise a sweep's results directory: done / failed / missing per grid point.
    Status(cli::status::StatusArgs),
    /// Remove orphaned (no longer planned) or failed replicas of a results directory.
    Clean(cli::clean::CleanArgs),
    /// Fit α, τ_c, z crossings and the jamming divergence; write fits.parquet.
    Fit(cli::fit::FitArgs),
    /// Draw a results directory as the paper's figures: DIR/report/index.html and summary.md.
    Report(cli::report::ReportArgs),
    /// Compare a results directory's fits with a stored reference.
    Check(cli::check::CheckArgs),
    /// Results directories side by side (or the values of one axis): overlaid curves and
    /// fits on one page, and the differences of every fit in combined standard errors.
    Compare(cli::compare::CompareArgs),
    /// The complex shear modulus G*(ω) of one saved snapshot.
    Moduli(cli::moduli::ModuliArgs),
    /// Print figures for the engine's hot paths.
    Bench(cli::bench::BenchArgs),
    /// Print the published description of every table.
    Schema(cli::schema::SchemaArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions {
        /// The shell, e.g. `wetfoam completions bash > ~/.local/share/bash-completion/completions/wetfoam`.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff), e.g. `wetfoam man > ~/.local/share/man/man1/wetfoam.1`.
    Man,
}

/// Generated text to stdout (a closed pipe loses only the text).
fn print_bytes(b: &[u8]) -> anyhow::Result<Exit> {
    use std::io::Write;
    let _ = std::io::stdout().write_all(b);
    Ok(Exit::Success)
}

/// The instruction set of the vectorised pair kernels: the widest this machine runs, or
/// the one `WETFOAM_SIMD` names (so that a whole run can be repeated on each path; results
/// are the same). The engine is told, it reads no environment.
fn choose_simd_path() {
    use wetfoam::engine::simd::SimdPath;
    if let Ok(asked) = std::env::var("WETFOAM_SIMD") {
        match SimdPath::named(&asked) {
            Ok(p) => {
                p.set_default();
            }
            Err(e) => wetfoam::errln!("warning: WETFOAM_SIMD: {e}; using {}", SimdPath::chosen().name()),
        }
    }
}

fn main() {
    let cli = Cli::parse();
    choose_simd_path();
    let result = match cli.command {
        Command::Run(a) => cli::run::main(a),
        Command::Bench(a) => cli::bench::main(a),
        Command::Plan(a) => cli::plan::main(a),
        Command::Fit(a) => cli::fit::main(a),
        Command::Moduli(a) => cli::moduli::main(a),
        Command::Check(a) => cli::check::main(a),
        Command::Compare(a) => cli::compare::main(a),
        Command::Report(a) => cli::report::main(a),
        Command::Sweep(a) => cli::sweep::main(a),
        Command::Status(a) => cli::status::main(a),
        Command::Clean(a) => cli::clean::main(a),
        Command::Merge(a) => cli::merge::main(a),
        Command::Slurm(a) => cli::slurm::main(a),
        Command::Schema(a) => cli::schema::main(a),
        Command::Completions { shell } => {
            let mut out = Vec::new();
            clap_complete::generate(
                shell,
                &mut <Cli as clap::CommandFactory>::command(),
                "wetfoam",
                &mut out,
            );
            print_bytes(&out)
        }
        Command::Man => {
            let mut out = Vec::new();
            clap_mangen::Man::new(<Cli as clap::CommandFactory>::command())
                .render(&mut out)
                .map_err(anyhow::Error::from)
                .and_then(|()| print_bytes(&out))
        }
    };
    match result {
        Ok(code) => std::process::exit(code as i32),
        Err(e) => {
            // a closed pipe (`wetfoam plan … | head`) is not an error
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            {
                std::process::exit(Exit::Success as i32);
            }
            wetfoam::errln!("error: {e:#}");
            std::process::exit(Exit::Error as i32);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    /// Every engine parameter is reachable from `wetfoam run`: `--set KEY=VALUE` changes
    /// it (numbers and flags to another value, choices to their default spelling), a word
    /// that is no value of a choice is an error naming the key, and so is an unknown key.
    #[test]
    fn every_parameter_is_reachable_from_run() {
        use wetfoam::engine::params::{ModelParams, PARAMETERS};
        let parse = |sets: &[String]| {
            let mut argv = vec!["wetfoam".to_string(), "run".into(), "--out".into(), "x".into()];
            for s in sets {
                argv.push("--set".into());
                argv.push(s.clone());
            }
            let cli = <Cli as clap::Parser>::try_parse_from(argv).expect("the command line parses");
            match cli.command {
                super::Command::Run(a) => a.params(),
                _ => unreachable!(),
            }
        };
        let base = toml::Table::try_from(ModelParams::default()).unwrap();
        for p in PARAMETERS {
            let (text, expect) = match &base[p.name] {
                toml::Value::Float(x) => (format!("{}", x * 1.5 + 1.0), toml::Value::Float(x * 1.5 + 1.0)),
                toml::Value::Integer(i) => (format!("{}", i + 1), toml::Value::Integer(i + 1)),
                toml::Value::Boolean(b) => (format!("{}", !b), toml::Value::Boolean(!b)),
                toml::Value::String(s) => {
                    let bad = parse(&[format!("{}=no_such_choice", p.name)]).unwrap_err().to_string();
                    assert!(bad.contains(p.name), "{bad}");
                    (s.clone(), toml::Value::String(s.clone()))
                }
                other => panic!("`{}` is {other:?}", p.name),
            };
            let got = parse(&[format!("{}={text}", p.name)]).unwrap_or_else(|e| panic!("--set {}: {e}", p.name));
            let got = toml::Table::try_from(ModelParams { seed: 0, ..got }).unwrap();
            assert_eq!(got[p.name], expect, "--set {}={text}", p.name);
        }
        let seed = parse(&["seed=18446744073709551615".into()]).unwrap();
        assert_eq!(seed.seed, u64::MAX);
        let unknown = parse(&["skni=0.4".into()]).unwrap_err().to_string();
        assert!(
            unknown.contains("no parameter `skni`") && unknown.contains("skin"),
            "{unknown}"
        );
        // a flag and a later --set of the same key: the --set holds
        let both = <Cli as clap::Parser>::try_parse_from([
            "wetfoam", "run", "--out", "x", "--tol", "1e-5", "--set", "tol=2e-5",
        ])
        .unwrap();
        let super::Command::Run(a) = both.command else {
            unreachable!()
        };
        assert_eq!(a.params().unwrap().tol, 2e-5);
    }

    /// Every subcommand and every flag or argument of every subcommand has a description in
    /// `--help` (clap's own consistency checks run too).
    #[test]
    fn every_flag_has_a_description() {
        let cli = Cli::command();
        cli.clone().debug_assert();
        let mut missing = vec![];
        for sub in cli.get_subcommands() {
            if sub.get_about().is_none() {
                missing.push(format!("wetfoam {}", sub.get_name()));
            }
            for arg in sub
                .get_arguments()
                .filter(|a| !matches!(a.get_id().as_str(), "help" | "version"))
            {
                if arg.get_help().is_none() && arg.get_long_help().is_none() {
                    missing.push(format!("wetfoam {} {}", sub.get_name(), arg.get_id()));
                }
            }
        }
        assert!(missing.is_empty(), "no description in --help: {missing:?}");
    }
}
