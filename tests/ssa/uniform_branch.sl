// A branch on a parameter stays a point branch in s2: only L-dependent values are lifted.
color uniform_branch(float use_spec = 1; float e = 20)
{
    float NdotL = max(dot(N, L), 0);
    color c = color(NdotL / PI);
    if (use_spec > 0.5)
        c += color(pow(max(dot(reflect(I, N), L), 0), e));
    return c;
}
