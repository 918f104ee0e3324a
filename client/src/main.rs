fn main() {
    std::process::exit(rmuq_client::cli::main());
}
