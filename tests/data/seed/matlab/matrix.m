function A=matrix(Q, a)
% Not shown in the 2006 report (ANNEX A); reconstructed for the deburr
% project: the 4x4 homogeneous transform [Q a; 0 0 0 1] from a 3x3
% orientation Q and a 3x1 translation a.
A=[Q, a; 0, 0, 0, 1];
