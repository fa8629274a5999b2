# Sourced by scripts/reproduce.sh (which defines P, RES, FIG, QUICK, say, plot, stamp).
# ---- Sec. IV.A: "ferromagnetic pairwise interactions in a (2,0) array" ----
# The candidate states of the (2,0) array on one hexagonal domain (those that do not fit it in
# their own cells), relaxed at several gamma; J1..J3 fitted to their energies (pucker fit).
pairs20() {
    t0=$(stamp)
    R=24
    gammas="25 30 40 60 80"; [ $QUICK = 1 ] && gammas="25 40"
    cats=""
    for g in $gammas; do
        c="$RES/pairs20_g$g.h5"
        rm -f "$c"
        $P candidates --array 2,0 --hex $R --gamma $g --catalog "$c" --method fire --quiet >/dev/null
        cats="$cats $c"
    done
    # shellcheck disable=SC2086
    $P fit $cats --csv > "$RES/pairs20.csv"
    plot pairs20 "set title '(2,0) array, hexagonal domain R = $R, eps = 0.1: fitted couplings (J > 0 antiferromagnetic)';
        set xlabel 'gamma'; set ylabel 'J / k a0^2 per pair'; set datafile separator ','; set key top right;
        set xzeroaxis;
        plot '$RES/pairs20.csv' skip 1 u 2:6:7 w yerrorlines pt 7 t 'J1', '' skip 1 u 2:8:9 w yerrorlines pt 5 t 'J2',
             '' skip 1 u 2:10:11 w yerrorlines pt 9 t 'J3'"
    j1=$(awk -F, 'NR>1 {printf "gamma %s: J1 %.2e +- %.1e J2 %.2e J3 %.2e; ", $2, $6, $7, $8, $10}' "$RES/pairs20.csv")
    say "pairs20: (2,0) array R=$R candidates, J1..J3 fits: $j1$(( $(stamp) - t0 )) s"
}
