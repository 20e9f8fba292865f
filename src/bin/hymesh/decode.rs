//! `hymesh decode`: a stream to PC2 (+ OBJ) or to a folder of OBJ frames, a frame at a time, the
//! outputs committed whole at the end.

use std::path::Path;
use std::process::ExitCode;

use hymesh::io::{ObjFolderWriter, Pc2Writer};
use hymesh::{DamageReport, Decoder};
use serde_json::json;

use crate::args::{names_folder, progress, same_file, usage, CliResult, MemoryArg};
use crate::out;

/// Where decoded frames go.
enum Sink {
    Pc2(Pc2Writer),
    Folder(ObjFolderWriter),
}

impl Sink {
    fn create(dec: &Decoder, output: &Path) -> CliResult<Sink> {
        let n = dec.frame_count();
        if names_folder(output) {
            return Ok(Sink::Folder(ObjFolderWriter::create(output, n)?));
        }
        let h = dec.header();
        let rate = h.frame_rate.map_or(1.0, |r| 1.0 / r);
        Ok(Sink::Pc2(Pc2Writer::create(output, dec.vertex_count(), n, h.start_frame.unwrap_or(0.0), rate)?))
    }

    fn frame(&mut self, i: usize, p: Option<&[[f32; 3]]>, triangles: &[[u32; 3]]) -> hymesh::Result<()> {
        match self {
            Sink::Pc2(w) => w.frame(p.expect("PC2 frames are filled in"), triangles),
            Sink::Folder(w) => w.frame(i, p, triangles),
        }
    }

    fn finish(self) -> hymesh::Result<()> {
        match self {
            Sink::Pc2(w) => w.finish(),
            Sink::Folder(w) => w.finish(),
        }
    }
}

/// Refuses outputs that cannot be written or would overwrite the input.
fn check_paths(input: &Path, output: &Path) -> CliResult<()> {
    if names_folder(output) {
        return if same_file(input, output) { usage("the output folder is the input") } else { Ok(()) };
    }
    let ext = output.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    if ext.as_deref() != Some("pc2") {
        return usage(format!(
            "{}: decode writes NAME.pc2 (with NAME.obj beside it) or a folder DIR/ of OBJ frames",
            output.display()
        ));
    }
    for o in [output.to_path_buf(), output.with_extension("obj")] {
        if same_file(input, &o) {
            return usage(format!("refusing to overwrite the input {} with the output", o.display()));
        }
    }
    Ok(())
}

pub fn run(
    input: &Path,
    output: &Path,
    keep_going: bool,
    json: bool,
    memory: MemoryArg,
    quiet: bool,
) -> CliResult<ExitCode> {
    check_paths(input, output)?;
    if keep_going {
        return run_keep_going(input, output, json, memory, quiet);
    }
    let mut dec = Decoder::open_with(input, &memory.options()).map_err(keep_going_hint)?;
    let n = dec.frame_count();
    let mut sink = Sink::create(&dec, output)?;
    let pb = progress(n, "decoding", quiet);
    let triangles = dec.triangles().to_vec();
    for f in 0..n {
        let p = dec.decode_frame(f).map_err(keep_going_hint)?;
        sink.frame(f, Some(&p), &triangles)?;
        pb.set_position(f as u64 + 1);
    }
    sink.finish()?;
    pb.finish_and_clear();
    if json {
        let out = json!({
            "input": input.display().to_string(), "output": output.display().to_string(),
            "frames": n, "intact_frames": n, "lost_frames": [], "damage": [],
        });
        out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    }
    if !quiet {
        eprintln!("{} -> {}: {n} frames", input.display(), output.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Points a user who hit a damaged stream to the recovery mode.
fn keep_going_hint(e: hymesh::Error) -> hymesh::Error {
    match e {
        hymesh::Error::Corrupt { offset, frame, message } => hymesh::Error::Corrupt {
            offset,
            frame,
            message: format!("{message} (decode --keep-going writes the intact frames)"),
        },
        e => e,
    }
}

/// `decode --keep-going`: writes every intact frame; exit 1 when the stream was damaged.
fn run_keep_going(input: &Path, output: &Path, json: bool, memory: MemoryArg, quiet: bool) -> CliResult<ExitCode> {
    let mut dec = Decoder::open_with(input, &memory.options().tolerant(true))?;
    let n = dec.frame_count();
    let triangles = dec.triangles().to_vec();
    let mut sink = Sink::create(&dec, output)?;
    let to_pc2 = matches!(sink, Sink::Pc2(_));
    // PC2 needs every frame: a lost frame holds the last intact one before it, and lost frames at
    // the start the first intact one (so they wait for it).
    let (mut last, mut waiting, mut intact) = (None::<Vec<[f32; 3]>>, 0usize, 0usize);
    let lost = dec.for_each_keep_going(|i, p| {
        intact += p.is_some() as usize;
        if !to_pc2 {
            return sink.frame(i, p, &triangles);
        }
        match (p, &last) {
            (Some(p), _) => {
                for _ in 0..std::mem::take(&mut waiting) {
                    sink.frame(i, Some(p), &triangles)?;
                }
                sink.frame(i, Some(p), &triangles)?;
                last = Some(p.to_vec());
            }
            (None, Some(l)) => sink.frame(i, Some(l), &triangles)?,
            (None, None) => waiting += 1,
        }
        Ok(())
    })?;
    let report = DamageReport::new(&dec, &lost);
    if intact == 0 {
        let cause = report.lost_frames.first().map(|l| l.cause.clone()).unwrap_or_default();
        return Err(hymesh::Error::InvalidAnimation(format!(
            "{}: no frame could be decoded, nothing written ({cause})",
            input.display()
        ))
        .into());
    }
    sink.finish()?;
    if !quiet {
        for l in report.lines() {
            eprintln!("hymesh: {l}");
        }
        eprintln!("{} -> {}: {intact} of {n} frames intact, {} lost", input.display(), output.display(), n - intact);
    }
    if json {
        let filled_with = if to_pc2 { "last intact frame before it" } else { "not written" };
        let out = json!({
            "input": input.display().to_string(), "output": output.display().to_string(),
            "frames": n, "intact_frames": intact, "lost_frames": report.lost_frames, "damage": report.damage,
            "lost_frame_written_as": filled_with,
        });
        out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    }
    Ok(if report.damaged() { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
