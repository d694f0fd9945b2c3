// Component assignment rebuilds the vector; compound assignment broadcasts floats.
color component()
{
    vector v = L;
    v.y = 0;
    v *= 2;
    v.x += N.x;
    return normalize(v);
}
