//! The task-file reader on any text: a task or a typed error; a task that validates builds its
//! problem (or says why not) and writes itself back to the same task.
#![no_main]

use libfuzzer_sys::fuzz_target;

use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(task) = Task::from_toml(text, "fuzz.toml") else {
        return;
    };
    if task.validate().is_err() {
        return;
    }
    let _ = Problem::new(&task);
    let again =
        Task::from_toml(&task.to_toml(), "again.toml").expect("a task's own TOML reads back");
    assert_eq!(again.to_toml(), task.to_toml());
});
