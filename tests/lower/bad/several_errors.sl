color f()
{
    float a = unknown1;
    vector b = cross(1, L);
    return color(a) + missing(b);
}
