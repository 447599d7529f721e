fn main() -> std::process::ExitCode {
    empathic::cli::main()
}
