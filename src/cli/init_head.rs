//! `gazestab init-head URDF [--out head.toml]`: proposes a head configuration from a URDF
//! ([`gazestab::robot::propose_head`]), prints what it found and why, and writes the file.

use gazestab::model::Model;
use gazestab::robot::propose_head;
use std::path::{Component, Path, PathBuf};

/// Arguments of `gazestab init-head`.
#[derive(Debug, clap::Args)]
pub struct InitHeadArgs {
    /// The robot's URDF.
    pub urdf: PathBuf,
    /// Where to write the head configuration (default: print it on standard output).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite `--out` if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Runs `gazestab init-head`.
pub fn run(a: InitHeadArgs) -> Result<(), String> {
    let model = Model::from_urdf_file(&a.urdf).map_err(|e| e.to_string())?;
    let urdf_ref = match &a.out {
        Some(out) => relative_to(&a.urdf, out.parent().unwrap_or(Path::new(""))),
        None => a.urdf.display().to_string(),
    };
    let p = propose_head(&model, &urdf_ref);
    let mut report = format!(
        "robot '{}' ({}): {} links, {} joint variables\n",
        model.name,
        a.urdf.display(),
        model.links.len(),
        model.nq()
    );
    for f in &p.findings {
        match &f.value {
            Some(v) if v.is_empty() => report += &format!("  {:<28} none — {}\n", f.key, f.why),
            Some(v) => report += &format!("  {:<28} {v} — {}\n", f.key, f.why),
            None => report += &format!("  {:<28} TODO — {}\n", f.key, f.why),
        }
    }
    let todos = p.findings.iter().filter(|f| f.value.is_none()).count();
    match &a.out {
        Some(out) => {
            if out.exists() && !a.force {
                return Err(format!(
                    "{}: exists; pass --force to overwrite it",
                    out.display()
                ));
            }
            std::fs::write(out, &p.toml)
                .map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
            print!("{report}");
            println!(
                "wrote {} ({todos} TODO{} left); check it with `gazestab inspect --robot {}`",
                out.display(),
                if todos == 1 { "" } else { "s" },
                out.display()
            );
        }
        None => {
            eprint!("{report}");
            print!("{}", p.toml);
        }
    }
    Ok(())
}

/// `path` as written from the folder `dir` (relative when both are relative or both can be
/// resolved, else absolute).
fn relative_to(path: &Path, dir: &Path) -> String {
    let abs = |p: &Path| -> Option<PathBuf> {
        let p = if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        };
        std::fs::canonicalize(p).ok()
    };
    let (Some(file), Some(dir)) = (abs(path), abs(dir)) else {
        return path.display().to_string();
    };
    let (f, d): (Vec<Component>, Vec<Component>) =
        (file.components().collect(), dir.components().collect());
    let common = f.iter().zip(&d).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..d.len() {
        rel.push("..");
    }
    for c in &f[common..] {
        rel.push(c.as_os_str());
    }
    rel.display().to_string()
}
