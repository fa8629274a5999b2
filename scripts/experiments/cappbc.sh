# Sourced by scripts/reproduce.sh (which defines P, RES, FIG, QUICK, say, plot, stamp).
# ---- Fig. cappbc(a): the cap of a (1,1) array with free boundaries, found by annealing ----
# The periodic (1,1) array first: its flat state's linear-stability gamma_c, and a relaxation at
# gamma = 20 from raised impurities that returns flat. Then the free hexagon (pucker anneal) at the
# same gamma: the annealed cap drawn in perspective, and a gamma scan of the cap against the free
# flat sheet (energy gain, cap height). eps = 0.1, k = 1; Langevin T0 = 0.01 falling linearly.
cappbc() {
    t0=$(stamp)
    jraw() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p" "$2"; } # jraw KEY FILE: a JSON number
    jv() { printf '%.6g' "$(jraw "$1" "$2")"; }                 # the same, 6 digits
    R=15; RS=10; steps=40000; gammas="14 16 17 18 19 20 21 22 23 24 25"
    [ $QUICK = 1 ] && { R=6; RS=6; steps=5000; gammas="16 18 20 22 24"; }
    gamma=20

    # -- periodic (1,1) array in a hexagonal cell of radius 6 --
    gc=$($P threshold --hex 6 --array 1,1 --eps 0.1 | sed -n 's/.*gamma_c = \([0-9.]*\).*/\1/p')
    $P relax --hex 6 --array 1,1 --eps 0.1 --gamma $gamma --pattern up --dz 0.1 --json --quiet \
        > "$RES/cappbc_periodic.json"
    prms=$(jv rms_height "$RES/cappbc_periodic.json")

    # -- the free cap for the figure --
    OPENBLAS_NUM_THREADS=1 $P anneal --radius $R --array 1,1 --eps 0.1 --gamma $gamma \
        --steps $steps --seed 1 --json --quiet --out "$RES/cappbc_nodes.csv" \
        --faces "$RES/cappbc_faces.csv" > "$RES/cappbc.json"
    f="$RES/cappbc.json"
    E=$(jraw energy "$f"); Ef=$(jraw flat_energy "$f"); dE=$(jv energy_below_flat "$f")
    hc=$(jv cap_height "$f"); hm=$(jv imp_height_mean "$f"); hmin=$(jv imp_height_min "$f")
    hmax=$(jv imp_height_max "$f"); kap=$(jv curvature "$f"); rs=$(jv sphere_radius "$f")
    nup=$(jv n_pucker_up "$f"); ndn=$(jv n_pucker_down "$f"); ts=$(jv seconds "$f")

    # -- triangles (z drawn magnified M times) and impurity markers for gnuplot --
    M=8
    awk -F, -v M=$M 'NR == FNR { if (FNR > 1) { x[FNR-2] = $1; y[FNR-2] = $2; z[FNR-2] = M*$3 }; next }
        FNR > 1 { for (k = 1; k <= 3; k++) print x[$k], y[$k], z[$k]; print x[$1], y[$1], z[$1]; print "" }' \
        "$RES/cappbc_nodes.csv" "$RES/cappbc_faces.csv" > "$RES/cappbc_triangles.dat"
    awk -F, -v M=$M 'NR > 1 && $4 == 1 { for (k = 0; k <= 6; k++) { a = k*3.14159265/3
        print $1 + 0.3*cos(a), $2 + 0.3*sin(a), M*$3 + 0.05 }; print "" }' \
        "$RES/cappbc_nodes.csv" > "$RES/cappbc_impurities.dat"
    tics=$(awk -v M=$M 'BEGIN { s = ""; for (v = -1; v <= 1.001; v += 0.25)
        s = s (s == "" ? "" : ", ") sprintf("\"%g\" %g", v, M*v); print s }')
    plot cappbc "set view equal xyz; set view 58,32,1.7; set lmargin 0; set rmargin 0;
        set title sprintf(\"Free (1,1) array, hexagon R = $R, gamma = $gamma, eps = 0.1: cap found by annealing\\nE = %.7f (flat sheet %.7f), cap height %.3f a0; periodic (1,1) gamma_c = %.2f\", $E, $Ef, $hc, $gc);
        set xlabel 'x / a0'; set ylabel 'y / a0'; set zlabel 'z / a0 (drawn x $M)' rotate parallel;
        set ztics ($tics); set cbtics ($tics); set cblabel 'z / a0';
        set colorbox user origin 0.88,0.25 size 0.025,0.45;
        set palette defined (0 '#2c7bb6', 0.5 '#ffffbf', 1 '#d7191c');
        set pm3d depthorder border lc rgb '#777777' lw 0.3; set key at screen 0.93, screen 0.86;
        splot '$RES/cappbc_triangles.dat' with polygons fc palette z notitle,
              '$RES/cappbc_impurities.dat' with polygons fc rgb 'black' notitle,
              NaN w p pt 7 ps 1 lc rgb 'black' t 'impurities'"

    # -- gamma scan: cap against the flat free sheet --
    echo "gamma,energy,flat_energy,energy_below_flat,cap_height,imp_height_mean,curvature,sphere_radius,e_bend" \
        > "$RES/cappbc_scan.csv"
    for g in $gammas; do
        OPENBLAS_NUM_THREADS=1 $P anneal --radius $RS --array 1,1 --eps 0.1 --gamma $g \
            --steps $((steps / 2)) --seed 1 --json --quiet > "$RES/cappbc_scan_$g.json"
        s="$RES/cappbc_scan_$g.json"
        echo "$g,$(jraw energy "$s"),$(jraw flat_energy "$s"),$(jraw energy_below_flat "$s"),$(jraw cap_height "$s"),$(jraw imp_height_mean "$s"),$(jraw curvature "$s"),$(jraw sphere_radius "$s"),$(jraw e_bend "$s")" \
            >> "$RES/cappbc_scan.csv"
    done
    onset=$(awk -F, 'NR > 1 && $4 > 1e-6 { print $1; exit }' "$RES/cappbc_scan.csv")
    plot cappbc_scan "set title 'Free (1,1) hexagon R = $RS, eps = 0.1: annealed state vs the flat free sheet';
        set xlabel 'gamma'; set ylabel 'E(flat) - E(annealed)'; set y2label 'cap height / a0';
        set ytics nomirror; set y2tics; set key top left; set datafile separator ',';
        set xrange [13:27]; set yrange [-0.0005:*]; set y2range [-0.05:*];
        set arrow from $gc, graph 0 to $gc, graph 1 nohead dt 2 lc rgb 'gray30';
        set label sprintf('periodic (1,1) gamma_c = %.2f (flat below)', $gc) at $gc, graph 0.55 right offset -0.5,0;
        plot '$RES/cappbc_scan.csv' skip 1 u 1:4 w lp pt 7 t 'energy gain of the cap',
             '' skip 1 u 1:5 axes x1y2 w lp pt 5 t 'cap height (right axis)'"
    say "cappbc: (1,1), eps=0.1, gamma=$gamma: periodic R=6 gamma_c=$gc, relaxed from dz=0.1 rms height $prms (flat); free R=$R annealed ($steps steps) E=$(printf %.9g $E) vs flat $(printf %.9g $Ef) (gain $dE), cap height $hc, impurity heights mean $hm [$hmin, $hmax], curvature $kap (sphere radius $rs), puckers $nup up / $ndn down, run $ts s; scan R=$RS: first gamma with a cap $onset; $(( $(stamp) - t0 )) s"
}
