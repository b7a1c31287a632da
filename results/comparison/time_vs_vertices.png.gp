set terminal pngcairo size 1250,700 font ',11' noenhanced
set output 'results/comparison/time_vs_vertices.png'
set logscale xy
set xlabel '|V|'
set ylabel 'time (init + solve) [s]'
set key outside right top
set grid
set title 'Time (initial map + solve) vs |V| per back-end: 7 shared meshes + Suzanne LODs, per-face constraints'
plot 'results/comparison/time_vs_vertices.png.dat' index 0 using 1:2 with points pt 7 ps 1.2 lc rgb '#1f77b4' title 'ipopt', 'results/comparison/time_vs_vertices.png.dat' index 1 using 1:2 with points pt 6 ps 1.2 lc rgb '#1f77b4' title 'ipopt (stopped at a limit; valid map)', 'results/comparison/time_vs_vertices.png.dat' index 2 using 1:2 with points pt 7 ps 1.2 lc rgb '#d62728' title 'newton', 'results/comparison/time_vs_vertices.png.dat' index 4 using 1:2 with points pt 7 ps 1.2 lc rgb '#2ca02c' title 'nlopt', 'results/comparison/time_vs_vertices.png.dat' index 5 using 1:2 with points pt 6 ps 1.2 lc rgb '#2ca02c' title 'nlopt (stopped at a limit; valid map)', 'results/comparison/time_vs_vertices.png.dat' index 6 using 1:2 with points pt 7 ps 1.2 lc rgb '#ff7f0e' title 'ceres', 'results/comparison/time_vs_vertices.png.dat' index 7 using 1:2 with points pt 6 ps 1.2 lc rgb '#ff7f0e' title 'ceres (stopped at a limit; valid map)', 'results/comparison/time_vs_vertices.png.dat' index 8 using 1:2 with points pt 7 ps 1.2 lc rgb '#9467bd' title 'none', 'results/comparison/time_vs_vertices.png.dat' index 10 using 1:2 with points pt 7 ps 1.2 lc rgb '#8c564b' title 'newton-e846853'
