function nxpoint=nextpoint(step, lastpoint, direction)

r=0.25; xn= 0; yn= 1;zn= 0.3; % center of sphere
nxpointongd=lastpoint+step*direction; % next point in the ground path
zpt=zn + sqrt(r^2 - (nxpointongd(1) - xn)^2 - (nxpointongd(2) - yn)^2 );
% corresponding z value
nxpoint=[nxpointongd(1) nxpointongd(2) zpt]; % new point on sphere
