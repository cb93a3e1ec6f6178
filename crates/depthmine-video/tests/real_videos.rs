//! Decoding and shot detection on the real clips of `shared/data/video` (skipped when absent).

use std::path::{Path, PathBuf};

use depthmine_video::{open_input, FrameSource, ShotDetector, ShotOptions, VideoError, VideoOptions};

fn video(name: &str) -> Option<PathBuf> {
    let Some(dir) = depthmine_groundtruth::locate_shared_data(Path::new(env!("CARGO_MANIFEST_DIR"))) else {
        eprintln!("skipped: shared/data not found (set DEPTHMINE_SHARED_DATA)");
        return None;
    };
    Some(dir.join("video").join(name))
}

fn decode_all(source: &mut dyn FrameSource) -> Vec<depthmine_video::Frame> {
    let mut frames = Vec::new();
    while let Some(f) = source.next_frame().expect("decodes") {
        frames.push(f);
    }
    frames
}

#[test]
fn decodes_every_clip_at_its_size() {
    for (name, frames, w, h) in [
        ("bikes.mp4", 250, 640, 272),
        ("carphone_pristine.mp4", 120, 176, 144),
        ("tree.avi", 0, 320, 240),
    ] {
        let Some(path) = video(name) else { return };
        let mut src = open_input(&path, &VideoOptions::default()).expect("opens");
        assert_eq!((src.size().width, src.size().height), (w, h), "{name}");
        let all = decode_all(src.as_mut());
        println!("{name}: {} frames", all.len());
        if frames > 0 {
            assert_eq!(all.len(), frames, "{name}");
        } else {
            assert!(all.len() > 30, "{name}");
        }
        for (i, f) in all.iter().enumerate() {
            assert_eq!(f.index, i);
            assert_eq!(f.rgb.len(), (w * h * 3) as usize);
        }
        // Not a constant image.
        let first = &all[0].rgb;
        assert!(first.iter().any(|&v| v != first[0]));
    }
}

#[test]
fn skipped_frames_leave_the_others_unchanged() {
    for name in ["bikes.mp4", "cut3r_room_13"] {
        let Some(path) = video(name) else { return };
        let all = decode_all(open_input(&path, &VideoOptions::default()).expect("opens").as_mut());
        let mut src = open_input(&path, &VideoOptions::default()).expect("opens");
        let (mut kept, mut skipped) = (Vec::new(), 0);
        for i in 0.. {
            if i % 3 == 0 {
                match src.next_frame().expect("decodes") {
                    Some(f) => kept.push(f),
                    None => break,
                }
            } else if src.skip_frame().expect("skips") {
                skipped += 1;
            } else {
                break;
            }
        }
        assert_eq!(
            kept.len() + skipped,
            all.len(),
            "{name}: every frame read or skipped once"
        );
        for f in &kept {
            assert_eq!(f.index % 3, 0, "{name}");
            assert!(
                f.rgb == all[f.index].rgb,
                "{name}: frame {} differs after skips",
                f.index
            );
        }
    }
}

/// One decode for both uses (the miner's single pass): the previews and the full frames
/// asked for are bit-identical to those of `next_preview` and `next_frame`.
#[test]
fn scanned_frames_are_the_previews_and_frames_of_separate_decodes() {
    for name in ["bikes.mp4", "cut3r_room_13"] {
        let Some(path) = video(name) else { return };
        let open = || open_input(&path, &VideoOptions::default()).expect("opens");
        let all = decode_all(open().as_mut());
        let mut previews = Vec::new();
        let mut src = open();
        while let Some(p) = src.next_preview().expect("decodes") {
            previews.push(p);
        }
        let mut src = open();
        let (mut n, mut full) = (0, 0);
        while let Some(s) = src.next_scanned(&mut |p| p.index % 4 == 0).expect("decodes") {
            assert_eq!(s.preview.index, n, "{name}");
            assert!(s.preview.rgb == previews[n].rgb, "{name}: preview {n} differs");
            assert_eq!(s.full.is_some(), n % 4 == 0, "{name}: frame {n}");
            if let Some(f) = s.full {
                assert_eq!(f.index, n);
                assert!(f.rgb == all[n].rgb, "{name}: frame {n} differs");
                full += 1;
            }
            n += 1;
        }
        assert_eq!((n, full), (all.len(), all.len().div_ceil(4)), "{name}");
    }
}

#[test]
fn downscales_to_the_working_size() {
    let Some(path) = video("bikes.mp4") else { return };
    let options = VideoOptions {
        max_long_side: Some(320),
        max_frames: Some(3),
        ..Default::default()
    };
    let mut src = open_input(&path, &options).expect("opens");
    let frames = decode_all(src.as_mut());
    assert_eq!(frames.len(), 3);
    assert_eq!((frames[0].size.width, frames[0].size.height), (320, 136));
}

/// Shots of bikes.mp4 from its full-size frames, or from the half-size previews the miner's
/// first pass uses: both at the cuts, and the same.
#[test]
fn bikes_shots_are_at_its_cuts() {
    let Some(path) = video("bikes.mp4") else { return };
    let shot_starts = |preview: bool| {
        let mut src = open_input(&path, &VideoOptions::default()).expect("opens");
        let mut detector = ShotDetector::new(ShotOptions::default());
        let next = |src: &mut dyn FrameSource| if preview { src.next_preview() } else { src.next_frame() };
        let mut frames = 0;
        while let Some(f) = next(src.as_mut()).expect("decodes") {
            let expected_size = if preview { (320, 136) } else { (640, 272) };
            assert_eq!((f.size.width, f.size.height), expected_size);
            assert_eq!(f.rgb.len(), 3 * expected_size.0 as usize * expected_size.1 as usize);
            assert_eq!(f.index, frames);
            detector.push(&f);
            frames += 1;
        }
        assert_eq!(frames, 250);
        detector.finish().iter().map(|s| s.start).collect::<Vec<usize>>()
    };
    let starts = shot_starts(false);
    println!("bikes.mp4 shot starts: {starts:?}");
    // The cuts, checked by eye; FFmpeg's scene filter (`select='gt(scene,0.3)'`) finds all but 76.
    let expected = [0usize, 30, 76, 137, 187, 242];
    assert_eq!(starts.len(), expected.len(), "{starts:?}");
    for (s, e) in starts.iter().zip(expected) {
        assert!(s.abs_diff(e) <= 1, "{starts:?} vs {expected:?}");
    }
    assert_eq!(shot_starts(true), starts, "half-size previews give other shots");
}

#[test]
fn bad_files_are_named_errors() {
    let dir = std::env::temp_dir().join(format!("depthmine-video-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let empty = dir.join("empty.mp4");
    std::fs::write(&empty, b"").expect("write");
    let text = dir.join("text.mp4");
    std::fs::write(&text, b"this is not a video\n".repeat(50)).expect("write");
    let missing = dir.join("missing.mp4");
    let opts = VideoOptions::default();
    assert!(matches!(open_input(&empty, &opts), Err(VideoError::Empty { .. })));
    assert!(matches!(open_input(&missing, &opts), Err(VideoError::Missing { .. })));
    let err = open_input(&text, &opts).err().expect("a text file is not a video");
    assert!(err.to_string().contains("text.mp4"), "{err}");
    let empty_folder = dir.join("frames");
    std::fs::create_dir_all(&empty_folder).expect("mkdir");
    assert!(open_input(&empty_folder, &opts).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn truncated_video_gives_its_first_frames_or_a_named_error() {
    let Some(path) = video("bikes.mp4") else { return };
    let bytes = std::fs::read(&path).expect("read");
    let dir = std::env::temp_dir().join(format!("depthmine-video-trunc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let cut = dir.join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).expect("write");
    match open_input(&cut, &VideoOptions::default()) {
        Ok(mut src) => {
            let mut n = 0;
            loop {
                match src.next_frame() {
                    Ok(Some(_)) => n += 1,
                    Ok(None) => break,
                    Err(e) => {
                        assert!(e.to_string().contains("cut.mp4"), "{e}");
                        break;
                    }
                }
            }
            assert!(n < 250, "a third of the file cannot hold every frame ({n})");
        }
        Err(e) => assert!(e.to_string().contains("cut.mp4"), "{e}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue #12, finding 9: a "video" that is a concat or HLS playlist made FFmpeg read other
/// local files. By default it is refused; `allow_any_demuxer` opens it as before.
#[test]
fn playlists_are_refused_unless_allowed() {
    let Some(bikes) = video("bikes.mp4") else { return };
    if !bikes.is_file() {
        eprintln!("skipped: {} missing", bikes.display());
        return;
    }
    let dir = std::env::temp_dir().join(format!("depthmine-playlist-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::copy(&bikes, dir.join("other.mp4")).expect("copy");
    let concat = dir.join("innocent.mp4");
    std::fs::write(&concat, "ffconcat version 1.0\nfile 'other.mp4'\n").expect("write");
    let hls = dir.join("stream.mp4");
    std::fs::write(
        &hls,
        "#EXTM3U\n#EXT-X-TARGETDURATION:10\n#EXTINF:10.0,\nother.mp4\n#EXT-X-ENDLIST\n",
    )
    .expect("write");
    for playlist in [&concat, &hls] {
        let e = match open_input(playlist, &VideoOptions::default()) {
            Ok(_) => panic!("{} opened as a video", playlist.display()),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains("playlists") && e.contains(&*playlist.to_string_lossy()),
            "{e}"
        );
    }
    let allowed = VideoOptions {
        allow_any_demuxer: true,
        ..VideoOptions::default()
    };
    assert!(
        open_input(&concat, &allowed).is_ok(),
        "with allow_any_demuxer the concat demuxer reads the other file"
    );
    assert!(open_input(&bikes, &VideoOptions::default()).is_ok());
    std::fs::remove_dir_all(&dir).ok();
}
