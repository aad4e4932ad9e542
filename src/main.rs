//! The `plantbranch` binary: thin — parse, initialise, run.

use std::process::ExitCode;

use clap::{Args, FromArgMatches, Parser, Subcommand};
use plantbranch::cli::{AnalyzeArgs, run_analyze};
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Analyze(args)) => match run_analyze(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(message) => {
                eprintln!("plantbranch: {message}");
                ExitCode::FAILURE
            }
        },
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

fn serve(args: ServeArgs) -> ExitCode {
    let config = Config::from(args);
    telemetry::init_tracing(config.log.format);
    match startup::serve(config) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("plantbranch: {e}");
            ExitCode::FAILURE
        }
    }
}
