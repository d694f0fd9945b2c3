// The dot product of two normalized vectors is known to lie in [-1, 1] up to rounding: the
// bounding variants intersect with that range (an `assume`), s1 is unchanged.
color assume_unit_dot(float e = 50)
{
    vector H = normalize(L - I);
    vector Nb = faceforward(normalize(N + 0.2 * vnoise(P * 4)), I);
    return color(pow(max(dot(Nb, H), 0), e));
}
