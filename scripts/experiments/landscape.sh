# Sourced by scripts/reproduce.sh (which defines P, RES, FIG, QUICK, say, plot, stamp).
# ---- docs/landscape.md: energy profile of the climbing-image NEB of a single impurity's flip
# (up -> down), hexagonal domain R = 6, eps = 0.1, k = 1, below (kt = 0.015169399110511, gamma
# 30.45: the climbing image is the flat state, index 1) and above (gamma = 55: the symmetric band
# climbs to the flat state, now index 2; pucker saddle escapes to the index-1 saddle below it) the
# gamma* = 46.92 where the flat state gains a second negative mode. A few seconds. ----

# "images":[{"arc":a,"energy":e},...] of a --json line -> "arc energy" rows
landscape_profile() {
    sed 's/.*"images":\[//; s/\].*//; s/},{/}\n{/g' | sed 's/.*"arc":\([^,]*\),"energy":\([^}]*\)}.*/\1 \2/'
}

# the value of a top-level number member of a --json line
landscape_num() {
    sed "s/.*\"$1\":\([^,}]*\).*/\1/"
}

landscape() {
    t0=$(stamp)
    M="--hex 6 --eps 0.1 --k 1"
    $P path $M --kappa-tilde 0.015169399110511 --from up --to down --images 11 --json --quiet \
        > "$RES/landscape_path_low.json"
    $P path $M --gamma 55 --from up --to down --images 11 --json --quiet \
        > "$RES/landscape_path_high.json" || true  # exit 1: index 2, reported
    $P saddle $M --gamma 55 --pattern up --flip 0 --json --quiet > "$RES/landscape_saddle_high.json"
    landscape_profile < "$RES/landscape_path_low.json" > "$RES/landscape_profile_low.dat"
    landscape_profile < "$RES/landscape_path_high.json" > "$RES/landscape_profile_high.dat"
    e_up_lo=$(landscape_num energy_from < "$RES/landscape_path_low.json")
    e_up_hi=$(landscape_num energy_from < "$RES/landscape_path_high.json")
    es_lo=$(landscape_num energy_saddle < "$RES/landscape_path_low.json")
    es_hi=$(landscape_num energy_saddle < "$RES/landscape_path_high.json")
    es_s=$(landscape_num energy_saddle < "$RES/landscape_saddle_high.json")
    ic_lo=$(landscape_num i_climb < "$RES/landscape_path_low.json")
    ic_hi=$(landscape_num i_climb < "$RES/landscape_path_high.json")
    awk -v i="$ic_lo" 'NR == i + 1' "$RES/landscape_profile_low.dat" > "$RES/landscape_climb_low.dat"
    awk -v i="$ic_hi" 'NR == i + 1' "$RES/landscape_profile_high.dat" > "$RES/landscape_climb_high.dat"
    plot landscape_profile "set title 'Flip of a single impurity, R = 6, {/Symbol e} = 0.1: CI-NEB energy profiles (11 images)';
        set xlabel 'distance along the band (metric of docs/landscape.md) / a_0';
        set ylabel '(E - E_{up}) / (k a_0^2)'; set key left center; set yrange [0:0.0108];
        plot '$RES/landscape_profile_low.dat' u 1:(\$2 - $e_up_lo) w lp pt 7 lc rgb '#1f77b4' t '{/Symbol g} = 30.45: climbing image = flat state, index 1',
             '$RES/landscape_climb_low.dat' u 1:(\$2 - $e_up_lo) w p pt 6 ps 3 lc rgb '#1f77b4' notitle,
             '$RES/landscape_profile_high.dat' u 1:(\$2 - $e_up_hi) w lp pt 5 lc rgb '#d62728' t '{/Symbol g} = 55: climbing image = flat state, index 2',
             '$RES/landscape_climb_high.dat' u 1:(\$2 - $e_up_hi) w p pt 4 ps 3 lc rgb '#d62728' notitle,
             ($es_s - $e_up_hi) w l dt 2 lc rgb '#d62728' t '{/Symbol g} = 55: index-1 saddle (pucker saddle --flip 0)'"
    say "landscape: R=6 eps=0.1 single flip; kt=0.015169399110511 barrier $(awk "BEGIN {print $es_lo - $e_up_lo}") (flat, index 1); gamma=55 flat $(awk "BEGIN {print $es_hi - $e_up_hi}") (index 2), saddle $(awk "BEGIN {print $es_s - $e_up_hi}") (index 1); $(( $(stamp) - t0 )) s"
}
