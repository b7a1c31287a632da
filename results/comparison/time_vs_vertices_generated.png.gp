set terminal pngcairo size 1250,700 font ',11' noenhanced
set output 'results/comparison/time_vs_vertices_generated.png'
set logscale xy
set xlabel '|V|'
set ylabel 'time (init + solve) [s]'
set key outside right top
set grid
set title 'Generated star-shaped meshes (icosphere, bumpy sphere, levels 3-6): optimum = eq. 7 itself'
plot 'results/comparison/time_vs_vertices_generated.png.dat' index 0 using 1:2 with points pt 7 ps 1.2 lc rgb '#1f77b4' title 'ipopt', 'results/comparison/time_vs_vertices_generated.png.dat' index 2 using 1:2 with points pt 7 ps 1.2 lc rgb '#d62728' title 'newton-e846853', 'results/comparison/time_vs_vertices_generated.png.dat' index 4 using 1:2 with points pt 7 ps 1.2 lc rgb '#2ca02c' title 'nlopt', 'results/comparison/time_vs_vertices_generated.png.dat' index 6 using 1:2 with points pt 7 ps 1.2 lc rgb '#ff7f0e' title 'ceres', 'results/comparison/time_vs_vertices_generated.png.dat' index 8 using 1:2 with points pt 7 ps 1.2 lc rgb '#9467bd' title 'none'
