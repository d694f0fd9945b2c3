//! A large stack for the recursive stages: the front end, lowering, the interpreter and the
//! code generator recurse once per nesting level. Nesting is limited by the parser, so this is
//! a safety margin, not a requirement: the limits are what keep deep input from overflowing.

const COMPILER_STACK_BYTES: usize = 256 << 20;

/// The panic payload of a resource the system refused (memory for a thread's stack): not a
/// bug, and the command line says so (`cli::guarded`).
#[derive(Debug)]
pub struct OutOfResources(pub String);

/// Runs `f` on a thread with a large stack.
pub fn with_big_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    std::thread::scope(|scope| {
        let handle = std::thread::Builder::new().name("shadecut-compiler".into()).stack_size(COMPILER_STACK_BYTES).spawn_scoped(scope, f);
        match handle {
            Ok(h) => match h.join() {
                Ok(v) => v,
                Err(panic) => std::panic::resume_unwind(panic),
            },
            Err(e) => std::panic::panic_any(OutOfResources(format!("cannot start the compiler's thread with its {} MiB stack: {e}", COMPILER_STACK_BYTES >> 20))),
        }
    })
}
