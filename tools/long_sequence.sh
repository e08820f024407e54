#!/usr/bin/env bash
# Usage: long_sequence.sh SYNTH_DIR FRAMES OUT_DIR
#
# A long sequence for memory and leak checks, without rendering or storing FRAMES images: OUT_DIR
# gets SYNTH_DIR's settings and palette, and frame i links to SYNTH_DIR's frame i mod N (N = its
# frame count). The synthetic camera path is a closed loop (its frame N would be frame 0), so the
# result is FRAMES / N laps of the same room, with ground truth (traj_w_c.txt, groundtruth.txt)
# repeated to match and timestamps continuing at the settings' frame rate. E.g.
#   rgbds_slam synth --out /tmp/tiny --frames 500 --width 160 --height 120
#   bash tools/long_sequence.sh /tmp/tiny 100000 /tmp/tiny100k
set -euo pipefail
if [ "$#" -ne 3 ]; then
  echo "usage: long_sequence.sh SYNTH_DIR FRAMES OUT_DIR" >&2
  exit 2
fi
source=$(cd "$1" && pwd)
frames=$2
out=$3
[[ "$frames" =~ ^[1-9][0-9]*$ ]] || { echo "long_sequence.sh: FRAMES is '$frames', expected a positive count" >&2; exit 2; }
[ -f "$source/traj_w_c.txt" ] || { echo "long_sequence.sh: $source/traj_w_c.txt is missing, expected a synthetic sequence (rgbds_slam synth)" >&2; exit 2; }
[ ! -e "$out" ] || { echo "long_sequence.sh: $out exists, expected a new folder" >&2; exit 2; }
count=$(wc -l <"$source/traj_w_c.txt")
fps=$(sed -n 's/^Camera.fps: *//p' "$source/settings.yaml")
mkdir -p "$out/rgb" "$out/depth" "$out/semantic_class"
cp "$source/settings.yaml" "$out/"
if [ -f "$source/semantic_palette.txt" ]; then cp "$source/semantic_palette.txt" "$out/"; fi
# The links (perl-base is on every Debian system; one process per folder).
for kind in rgb depth semantic_class; do
  perl -e 'my ($n, $c, $s, $o, $k) = @ARGV; for my $i (0 .. $n - 1) {
    symlink(sprintf("%s/%s_%d.png", $s, $k, $i % $c), sprintf("%s/%s_%d.png", $o, $k, $i))
      or die "long_sequence.sh: cannot link $o/${k}_$i.png: $!\n"; }' \
    "$frames" "$count" "$source/$kind" "$out/$kind" "$kind"
done
awk -v n="$frames" -v c="$count" '{ line[NR - 1] = $0 } END { for (i = 0; i < n; ++i) print line[i % c] }' \
  "$source/traj_w_c.txt" >"$out/traj_w_c.txt"
awk -v n="$frames" -v fps="$fps" 'NR == 1 { print; next } { row[NR - 2] = $0; c = NR - 1 }
  END { for (i = 0; i < n; ++i) { split(row[i % c], f, " "); $0 = row[i % c];
        $1 = sprintf("%.6f", i / fps); print } }' "$source/groundtruth.txt" >"$out/groundtruth.txt"
echo "long_sequence.sh: $out: $frames frames, $((frames / count)) laps of $source ($count frames)"
