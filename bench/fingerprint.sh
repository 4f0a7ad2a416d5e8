#!/usr/bin/env bash
# bench/fingerprint.sh BUILD_DIR OUT_DIR: runs every stage of ibvr-bake and the renderers on shared
# volumes (from $IBVR_DATA) and on the demo volume with fixed parameters, and writes
# OUT_DIR/manifest.txt, the SHA-256 of every file they produced, one line per file in name order.
#
# For refactors that must not change behaviour: run it with the build before and after the change
# and diff the two manifests; every line must match (a renamed output shows as one line gone and one
# added). Takes a few minutes on 2 cores.
set -euo pipefail
build=$(cd "$1" && pwd)
out=$2
: "${IBVR_DATA:?IBVR_DATA must point at the shared data (volumes/)}"
bake=$build/baker/ibvr-bake
render=$build/samples/render/ibvr-render
rm -rf "$out"
mkdir -p "$out"
cd "$out"
head=$IBVR_DATA/volumes/ct_head_headsq_64x64x93_int16.nrrd
mri=$IBVR_DATA/volumes/mri_head_headmrvolume_48x62x42_uint8.nrrd
chest=$IBVR_DATA/volumes/ct_chest_lidc2_256x256x133_uint8.nrrd
cam="--eye 0,-400,150 --at 0,0,0 --up 0,0,1 --fov 30 --size 80x64"
run() { echo "+ $*" >>log.txt; "$@" >>log.txt 2>&1; }

run "$bake" demo-volume --size 48 -o demo.nrrd
run "$bake" truth "$head" --tf ct-bone $cam -o truth.png
run "$bake" truth "$head" --tf ct-skin $cam --over 0.1,0.2,0.3 --clip=0,1,0,0 -o truth_clip.png
run "$bake" truth "$mri" --tf generic --views sphere:5 --size 40x40 --threads 2 -o truth_views
run "$bake" slices "$head" --tf ct-bone --views sphere:4 --size 48x40 --slices 5 -o slices
run "$bake" slices "$mri" --tf generic --views rings:1:120 --size 32x32 --slice-depths 100,150,200 --bits 16 --npy -o slices16
run "$bake" proxy "$head" --tf ct-bone --faces 2000 -o proxy.ply
run "$bake" proxy "$head" --tf ct-bone --faces 2000 --clip=0,-1,0,10 -o proxy_clip.ply
run "$bake" keyviews slices --proxy proxy.ply -o keyviews
run "$bake" pack keyviews --proxy proxy.ply --level 5 -o packed.olf
run "$bake" bake "$head" --views sphere:12 --size 48x48 --slices 6 --faces 2000 --level 5 -o bake.olf
mkdir kept
run "$bake" bake "$mri" --views sphere:10 --size 40x40 --slices 5 --proxy sphere --level 5 --keep-slices kept -o bake_kept.olf
run "$bake" bake "$head" --views sphere:10 --size 40x40 --slices 5 --faces 2000 --editable --level 5 -o bake_edit.olf
run "$bake" bake "$head" --views sphere:10 --size 40x40 --slices 5 --faces 2000 --clip=0,1,0,5 --no-depth --depth-scale 2 --level 5 -o bake_clip.olf
run "$bake" recut bake_edit.olf --clip=1,0,0,0 -o recut.olf
run "$bake" bake "$chest" --tf ct-skin --views rings:2:45 --size 64x64 --slices 8 --faces 3000 --level 3 -o chest.olf
run "$bake" bake demo.nrrd --views hemisphere:8 --size 32x32 --slices 4 --proxy sphere --level 3 -o demo.olf
"$bake" inspect --json bake.olf >inspect.json 2>>log.txt
"$bake" inspect chest.olf 2>>log.txt | grep -v -i "seconds\|time" >inspect.txt || true
run "$render" bake.olf --views rings:1:90 --size 64x64 -o render_views
run "$render" chest.olf --eye 0,-600,100 --at 0,0,0 --up 0,0,1 --fov 30 --size 96x80 --over 0,0,0 -o render_chest.png
run "$render" recut.olf --eye 300,-300,100 --at 0,0,0 --up 0,0,1 --fov 30 --size 64x64 -o render_recut.png
find . -type f ! -name log.txt ! -name manifest.txt -print0 | sort -z | xargs -0 sha256sum >manifest.txt
echo "fingerprint: $(wc -l <manifest.txt) files in $out/manifest.txt"
