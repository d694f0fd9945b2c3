color f()
{
    float x = (S + T * 2;
    return color(x);
}
