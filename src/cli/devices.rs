//! `lumel devices`: the Vulkan devices the loader sees.

use anyhow::{Context, Result};
use clap::Args;

#[derive(Args, Debug)]
pub struct DevicesArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Lists the devices.
pub fn run(args: DevicesArgs) -> Result<bool> {
    let devices = lumel::gpu::list_devices().context("listing Vulkan devices")?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&devices).context("encoding devices")?
        );
        return Ok(true);
    }
    if devices.is_empty() {
        outln!("no Vulkan devices (install a driver, e.g. mesa-vulkan-drivers for lavapipe)");
    }
    for d in &devices {
        outln!("{}", d.line());
    }
    Ok(true)
}
