color f(float n = 4)
{
    float s = 0;
    for (float i = 0; i < n; i += 1)
        s += 1;
    return color(s);
}
