void nothing(float x) { return; }
color f()
{
    return color(nothing(1));
}
