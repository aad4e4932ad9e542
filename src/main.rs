//! The `plantbranch` binary: thin — parse, initialise, run.

use std::process::ExitCode;

use clap::{Args, FromArgMatches, Parser, Subcommand};
use plantbranch::cli::{AnalyzeArgs, HealthcheckArgs, run_analyze, run_healthcheck};
use plantbranch::config::{Config, ServeArgs};
use plantbranch::{startup, telemetry};

#[derive(Debug, Parser)]
#[command(name = "plantbranch", version, about = "Find, count and draw the branches of a plant in a photo")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the HTTP service (the default with no subcommand; flags also read from PLANTBRANCH_*).
    Serve(ServeArgs),
    /// Analyse one photo and print the analysis JSON on stdout.
    Analyze(AnalyzeArgs),
    /// Exit 0 when the service on this machine answers `GET /healthz` with 200 (for `HEALTHCHECK`).
    Healthcheck(HealthcheckArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Analyze(args)) => report(run_analyze(&args)),
        Some(Command::Healthcheck(args)) => report(run_healthcheck(&args)),
        Some(Command::Serve(args)) => serve(args),
        None => {
            // No subcommand: `serve` with its defaults and the PLANTBRANCH_* environment.
            let matches =
                ServeArgs::augment_args(clap::Command::new("plantbranch serve")).get_matches_from(["plantbranch"]);
            match ServeArgs::from_arg_matches(&matches) {
                Ok(args) => serve(args),
                Err(e) => e.exit(),
            }
        }
    }
}

/// Exit status for a command's result; the error is one line on stderr.
fn report(result: Result<(), String>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("plantbranch: {message}");
            ExitCode::FAILURE
        }
    }
}

fn serve(args: ServeArgs) -> ExitCode {
    let config = Config::from(args);
    telemetry::init_tracing(config.log.format);
    report(startup::serve(config).map_err(|e| e.to_string()))
}
