//! The `iivs` command line: a thin layer over the library (see `iivs --help`).

mod cli;

fn main() {
    std::process::exit(cli::run());
}
