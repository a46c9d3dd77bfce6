function [trj, label_all]=path(points, step, pf, direction, nextdirection, n, t)

%for number of int. point do
for ii=1:(points)

%nextpoint
if ii~=1 %We dont want to do this for the first point we already know
pf=nextpoint(step,pf,direction); %find the new coordinates
end

% Calculation of the new Orientation Qf
vz=(n-pf)/0.25;
xo=nextdirection;
vx=cross(xo, vz);
vx=-vx/norm(vx);
vy=cross(vz,vx); vy=vy/norm(vy);
Qf=[vx', vy', vz'];

label=1; %A variable so we can see if there is a reach error, per default 1

if ii~=1 %We dont want to do this for the first point we already know
[t, label]=reach(pf,Qf,t); %Calculates the joint angles
end

% In case angles are multiples of pi we set it back
for ti=1:6
while t(ti)>(2*pi)
t(ti)=t(ti)-(2*pi);
end
while t(ti)<(-2*pi)
t(ti)=t(ti)+(2*pi);
end
end

trj(ii,:)=t; % writing the new angles to trj
label_all(ii)=label; %Writing the labels
end
