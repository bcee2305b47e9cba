//! The `worker` binary: [`lvcal_worker::main_from`] with this process's command line.

fn main() -> std::process::ExitCode {
    match lvcal_worker::main_from(std::env::args_os()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
