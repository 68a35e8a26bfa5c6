//! `biped serve`: the web app and its JSON API (the `biped-server` crate), on loopback unless
//! asked otherwise.

use anyhow::Result;
use std::io::Write;
use std::net::IpAddr;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `biped serve`.
#[derive(clap::Args)]
pub(crate) struct ServeArgs {
    /// The address to listen on. Anything but loopback lets other machines in, and is warned of.
    #[arg(long, default_value = "127.0.0.1")]
    host: IpAddr,
    /// The port (0 picks a free one).
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// A folder of model files (`NAME.toml`, its design problem `NAME.problem.toml`) to offer
    /// beside the built-in robots.
    #[arg(long)]
    models: Option<PathBuf>,
    /// Another name the server is reached by (the `Host` header), beyond its address.
    #[arg(long)]
    public_name: Option<String>,
    /// Seconds after which a design or simulation is stopped.
    #[arg(long, default_value_t = 20.0)]
    time_limit: f64,
    /// Designs and simulations at once (the machine's cores by default).
    #[arg(long)]
    workers: Option<usize>,
}

pub(crate) fn run(args: &ServeArgs, out: &mut dyn Write) -> Result<()> {
    if !(args.time_limit > 0.0 && args.time_limit <= 3600.0) {
        anyhow::bail!("--time-limit must be in (0, 3600] seconds, got {}", args.time_limit);
    }
    if args.workers == Some(0) {
        anyhow::bail!("--workers must be at least 1");
    }
    if !args.host.is_loopback() {
        eprintln!(
            "warning: serving on {}, where other machines can reach it; the API has no authentication and runs designs for anyone who asks",
            args.host
        );
    }
    let defaults = biped_server::Config::default();
    let workers = args.workers.unwrap_or(defaults.workers);
    let config = biped_server::Config {
        host: args.host,
        port: args.port,
        models: args.models.clone(),
        time_limit: Duration::from_secs_f64(args.time_limit),
        workers,
        queue: 4 * workers,
        public_name: args.public_name.clone(),
        ..defaults
    };
    biped_server::run(config, out)?;
    Ok(())
}
