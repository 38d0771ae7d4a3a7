#[test]
fn probe() {
    use platoon_data::{extract::*, ngsim::*};
    let p = std::path::Path::new("/var/tmp/probe_combined.csv.gz");
    let t0 = std::time::Instant::now();
    let mut n = 0u64;
    let mut cb = |_b: u64| n += 1;
    let d = read_ngsim(p, &NgsimOptions::default(), Some(&mut cb)).unwrap();
    println!("all: {:?} vehicles {} in {:?}, {} callbacks", d.stats, d.vehicles.len(), t0.elapsed(), n);
    let t0 = std::time::Instant::now();
    let s = extract_spans(&d, "x", &ExtractOptions::default());
    println!("spans {} in {:?}", s.len(), t0.elapsed());
    let t0 = std::time::Instant::now();
    let d = read_ngsim(p, &NgsimOptions { location: Some("US-101".into()) }, None).unwrap();
    println!("us-101: {:?} vehicles {} in {:?}", d.stats, d.vehicles.len(), t0.elapsed());
    let s = extract_spans(&d, "x", &ExtractOptions::default());
    println!("spans {}", s.len());
    let st = std::fs::read_to_string("/proc/self/status").unwrap();
    println!("{}", st.lines().filter(|l| l.starts_with("VmHWM")).collect::<Vec<_>>().join(" "));
}
