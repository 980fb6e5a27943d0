//! `esk_afl TARGET`: one `esk_fuzz` target under AFL++ (`fuzz/run` starts it through
//! `cargo afl fuzz`). `esk_afl seeds DATA OUT` writes every target's seeds to `OUT/<target>/`.

use std::path::Path;

use esk_fuzz::{CappedAlloc, Target, seeds, watch_input};

#[global_allocator]
static ALLOC: CappedAlloc = CappedAlloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["seeds", data, out] => write_seeds(Path::new(data), Path::new(out)),
        [name] => {
            let Some(target) = Target::from_name(name) else { usage() };
            afl::fuzz!(|data: &[u8]| {
                watch_input(data);
                target.run(data);
            });
        }
        _ => usage(),
    }
}

fn write_seeds(data: &Path, out: &Path) {
    for target in Target::ALL {
        let dir = out.join(target.name());
        std::fs::create_dir_all(&dir).expect("seed folder");
        let seeds = seeds(target, Some(data));
        for (name, bytes) in &seeds {
            std::fs::write(dir.join(name), bytes).expect("seed written");
        }
        println!("{:>8}: {} seeds", target.name(), seeds.len());
    }
}

fn usage() -> ! {
    let names: Vec<&str> = Target::ALL.iter().map(|t| t.name()).collect();
    eprintln!("usage: esk_afl {} | esk_afl seeds DATA OUT", names.join("|"));
    std::process::exit(2)
}
