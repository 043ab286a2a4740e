use clap::Parser;

fn main() {
    let cli = thinsheet::cli::Cli::parse();
    // The whole command is one job on rayon's pool (why: `thinsheet::on_pool`).
    let code = match thinsheet::on_pool(|| thinsheet::cli::main_with(cli)) {
        Ok(code) => code,
        Err(f) => {
            eprintln!("error: {}", f.message);
            f.code
        }
    };
    std::process::exit(code);
}
