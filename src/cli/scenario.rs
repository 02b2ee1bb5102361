//! `iivs scenario --keys`: the scenario key reference (every key, its value in the embedded
//! Section V scenario and its meaning), from [`iivs::sim::scenario::keys`]; `--columns`:
//! trajectory.csv's columns, from [`iivs::sim::columns`].

use iivs::sim::scenario::keys;
use iivs::sim::Scenario;

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// Print every scenario key with its Section V value and meaning (markdown, docs/keys.md).
    #[arg(long)]
    keys: bool,
    /// Print every column of trajectory.csv with its unit and meaning (markdown,
    /// docs/columns.md).
    #[arg(long, conflicts_with = "keys")]
    columns: bool,
}

pub fn run(args: Args) -> CliResult {
    if args.columns {
        print!("{}", iivs::sim::columns::reference());
        return Ok(());
    }
    if !args.keys {
        return Err(
            "nothing to do: `iivs scenario --keys` prints the key reference, \
                    `--columns` trajectory.csv's columns"
                .into(),
        );
    }
    let default = Scenario::load(None, &[])?;
    let value = serde_json::to_value(&default).map_err(|e| e.to_string())?;
    print!("{}", keys::reference(&value));
    Ok(())
}
