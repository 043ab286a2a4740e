use clap::Parser;

fn main() {
    let cli = thinsheet::cli::Cli::parse();
    let code = match thinsheet::cli::main_with(cli) {
        Ok(code) => code,
        Err(f) => {
            eprintln!("error: {}", f.message);
            f.code
        }
    };
    std::process::exit(code);
}
