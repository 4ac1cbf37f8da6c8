use super::*;

fn rows(n: usize) -> (Vec<f64>, [Vec<f64>; 3]) {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
    let g = std::array::from_fn(|a| {
        (0..n)
            .map(|k| ((k * 7919 + a * 104_729) % 1000) as f64 * 1.234_567_891e-9 - 3e-7)
            .collect()
    });
    (t, g)
}

fn read_all(path: &Path, layout: &Layout) -> Result<Chunk, RecordError> {
    let r = RecordReader::open(path, layout)?;
    let mut all = Chunk {
        first_row: 1,
        time: r.has_time().then(Vec::new),
        ..Default::default()
    };
    let mut next = 1;
    r.for_each_chunk(|c: &Chunk| -> Result<(), RecordError> {
        assert_eq!(c.first_row, next);
        next += c.len() as u64;
        if let (Some(t), Some(ct)) = (all.time.as_mut(), &c.time) {
            t.extend(ct);
        }
        for a in 0..3 {
            all.gyro[a].extend(&c.gyro[a]);
        }
        Ok(())
    })?;
    Ok(all)
}

#[test]
fn written_records_read_back_bit_for_bit_in_both_formats() {
    let dir = tempfile::tempdir().unwrap();
    // More than one chunk, and not a multiple of it.
    let n = CHUNK_ROWS + 12_345;
    let (t, g) = rows(n);
    for name in ["rec.parquet", "rec.csv"] {
        let path = dir.path().join(name);
        let written = write_record(&path, |sink| -> Result<(), RecordError> {
            for s in (0..n).step_by(100_000) {
                let e = (s + 100_000).min(n);
                sink.write(&t[s..e], [&g[0][s..e], &g[1][s..e], &g[2][s..e]])?;
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(written, n as u64);
        let back = read_all(&path, &written_layout()).unwrap();
        assert_eq!(back.time.as_deref(), Some(&t[..]), "{name}");
        assert_eq!(back.gyro, g, "{name}");
        // Nothing but the records in the folder (no temporary file).
        let files = std::fs::read_dir(dir.path()).unwrap().count();
        assert!(files <= 2, "{files}");
    }
    let r = RecordReader::open(&dir.path().join("rec.parquet"), &written_layout()).unwrap();
    assert_eq!(r.rows(), Some(n as u64));
}

#[test]
fn a_failed_fill_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["a.parquet", "a.csv"] {
        let path = dir.path().join(name);
        let e = write_record(&path, |sink| -> Result<(), String> {
            sink.write(&[0.0], [&[1.0], &[2.0], &[3.0]])
                .map_err(|e| e.to_string())?;
            Err("stop".to_string())
        });
        assert_eq!(e, Err("stop".to_string()));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}

impl From<RecordError> for String {
    fn from(e: RecordError) -> Self {
        e.to_string()
    }
}

fn csv(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("r.csv");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_csv_values_name_row_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let layout = Layout::for_unit(Unit::DegPerH);
    let header = "t_s, gx_deg_h ,gy_deg_h,\"gz_deg_h\"\n";
    let cases = [
        (
            "0,1,2,3\n0.01,1,NaN,3\n",
            "row 2 (line 3), column `gy_deg_h`: NaN",
        ),
        (
            "0,1,2,3\n0.01,1,2,inf\n",
            "row 2 (line 3), column `gz_deg_h`: inf",
        ),
        (
            "0,1,2,3\n0.01,,2,3\n",
            "row 2 (line 3), column `gx_deg_h`: empty",
        ),
        (
            "0,1,2,3\nabc,1,2,3\n",
            "row 2 (line 3), column `t_s`: \"abc\" is not a number",
        ),
        (
            "0,1,2,3\n0.01,1,2\n",
            "line 3 has 3 fields, the header has 4",
        ),
        ("0,1,2,3\n\n0.02,1,2,3\n", "line 3 has 0 fields"),
    ];
    for (body, expected) in cases {
        let p = csv(dir.path(), &format!("{header}{body}"));
        let e = read_all(&p, &layout).unwrap_err().to_string();
        assert!(e.contains(expected), "{expected}: {e}");
    }
    // Trailing empty lines are fine, and whitespace around the numbers.
    let p = csv(
        dir.path(),
        &format!("{header}0, 1 ,2,3\n0.01,1e-3,-2,3.5\n\n\n"),
    );
    let ok = read_all(&p, &layout).unwrap();
    assert_eq!(ok.gyro[0], [1.0, 1e-3]);
    // A missing column names itself, what the file has and how to name others.
    let p = csv(dir.path(), "t_s,gx_rad_s,gy_rad_s,gz_rad_s\n0,1,2,3\n");
    let e = RecordReader::open(&p, &layout).unwrap_err().to_string();
    assert!(
        e.contains("no column `gx_deg_h`") && e.contains("gz_rad_s") && e.contains("--columns"),
        "{e}"
    );
}

#[test]
fn bad_parquet_values_and_types_name_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, mut df: DataFrame| {
        let p = dir.path().join(name);
        let f = File::create(&p).unwrap();
        ParquetWriter::new(f).finish(&mut df).unwrap();
        p
    };
    use polars::prelude::*;
    let layout = Layout::for_unit(Unit::RadPerS);
    let nan = write(
        "nan.parquet",
        df!("gx_rad_s" => [1.0, 2.0, 3.0], "gy_rad_s" => [1.0, f64::NAN, 3.0], "gz_rad_s" => [0.0, 0.0, 0.0]).unwrap(),
    );
    let e = read_all(&nan, &layout).unwrap_err().to_string();
    assert!(e.contains("row 2, column `gy_rad_s`: NaN"), "{e}");
    let null = write(
        "null.parquet",
        df!("gx_rad_s" => [Some(1.0), Some(2.0), None], "gy_rad_s" => [1.0, 2.0, 3.0], "gz_rad_s" => [0.0, 0.0, 0.0]).unwrap(),
    );
    let e = read_all(&null, &layout).unwrap_err().to_string();
    assert!(e.contains("row 3, column `gx_rad_s`: null"), "{e}");
    let text = write(
        "text.parquet",
        df!("gx_rad_s" => ["a"], "gy_rad_s" => [1.0], "gz_rad_s" => [0.0]).unwrap(),
    );
    let e = RecordReader::open(&text, &layout).unwrap_err().to_string();
    assert!(e.contains("column `gx_rad_s` is str, not a number"), "{e}");
    // Integers and f32 are numbers; no t_s is fine.
    let ints = write(
        "ints.parquet",
        df!("gx_rad_s" => [1i64, 2], "gy_rad_s" => [1.5f32, 2.5], "gz_rad_s" => [0u32, 7]).unwrap(),
    );
    let c = read_all(&ints, &layout).unwrap();
    assert_eq!(c.gyro, [vec![1.0, 2.0], vec![1.5, 2.5], vec![0.0, 7.0]]);
    assert!(c.time.is_none());
    let garbage = dir.path().join("garbage.parquet");
    std::fs::write(&garbage, b"not parquet at all").unwrap();
    let e = RecordReader::open(&garbage, &layout)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("garbage.parquet") && e.contains("Parquet"),
        "{e}"
    );
    let e = RecordReader::open(&dir.path().join("x.txt"), &layout)
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown record format"), "{e}");
}

#[test]
fn units_parse_by_name_and_convert() {
    assert_eq!("deg/h".parse::<Unit>(), Ok(Unit::DegPerH));
    assert!(
        "furlong"
            .parse::<Unit>()
            .unwrap_err()
            .contains("rad/s, deg/s, deg/h")
    );
    assert_eq!(Layout::for_unit(Unit::Arcsec).gyro[2], "gz_arcsec");
    assert!(Unit::Arcsec.is_increment() && !Unit::DegPerS.is_increment());
    assert!((Unit::DegPerH.to_si() * 3600.0 * 180.0 / std::f64::consts::PI - 1.0).abs() < 1e-15);
}
