color f()
{
    float x = S > 0.5 ? 1;
    return color(x);
}
