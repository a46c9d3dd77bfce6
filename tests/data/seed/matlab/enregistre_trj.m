function etat=enregistre_trj(trj, dT, filename)
%Expects a dT, a filename and a nx6 matrix in the following format
%[ teta1_1 teta1_2
% teta2_1 teta2_2
% teta3_1 teta3_2
% teta4_1 teta4_2
% teta5_1 teta5_2
% teta6_1 teta6_2 ] here with 6 tetas and 2 points

etat=0;
trj=trj';
[a, z]=size(trj);          % Dimensions of trj

if a==6

    fid=fopen(filename, 'w'); %trying to write the file
    if fid==0
        disp('Cant write the file:'); filename
    else
    fprintf(fid, '%10.0f ', z);      %Line numbers
    fprintf(fid, '%10.5f \n', dT);  %dT
    for i=1:z
        fprintf(fid, '%5.9f %5.9f %5.9f %5.9f %5.9f %5.9f \n', trj(:,i));
        % writing the lines with the angles
    end
    fclose(fid);
    etat=1;
end
else
    disp('the matrix does not have 6 angles!');
end
end
