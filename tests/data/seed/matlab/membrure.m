function a=membrure(teta,a,b )
% computing the a matrix
a=[a*cos(teta);a*sin(teta); b];
