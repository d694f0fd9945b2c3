color f()
{
    float s = 0;
    for (float i = 0; i < 4; i += 1)
        if (L.x > 0) i += 1;
    return color(s);
}
